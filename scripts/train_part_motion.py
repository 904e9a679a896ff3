#!/usr/bin/env python3
"""Train partparse's part-motion head (lib/parse/part_motion.h) — which of the six parts a prompt moves.

  prepare  labelled prompts (data/parse/labelled/*.json, the free-form sets tests/parse/freeform_prompts*.json
           and corpus rows) + their left/right mirrors -> one JSON list for partparse-features
  train    partparse-features' NPZ (MiniLM token states, labels, the meaning parser's bits) -> the head's
           weights (safetensors) and a report

Debian's python3-torch (CPU). `make train-parse` runs the whole recipe; docs/tools/partparse.md.
"""
import argparse
import json
import math
import random
import re
import struct
import sys

import numpy as np

PARTS = ["head", "left_arm", "right_arm", "torso", "left_leg", "right_leg"]
MIRROR_PART = [0, 2, 1, 3, 5, 4]
_SIDE = re.compile(r"\b(left|right)(wards?)?\b", re.IGNORECASE)


def mirror_text(text):
    """The prompt with left and right swapped (leftward(s) <-> rightward(s)), keeping capitals."""
    def swap(m):
        w = m.group(1)
        o = "right" if w.lower() == "left" else "left"
        if w[0].isupper():
            o = o.capitalize()
        if w.isupper():
            o = o.upper()
        return o + (m.group(2) or "")
    return _SIDE.sub(swap, text)


def mirror_moving(moving):
    idx = sorted(MIRROR_PART[PARTS.index(p)] for p in moving)
    return [PARTS[i] for i in idx]


def corpus_rows(path, count, seed):
    """Sentences of a `motiongen corpus` NPZ with their moving parts: a part moves when its action is not
    the part's rest."""
    z = np.load(path)
    names = [str(n) for n in z["action_names"]]
    text = z["text"]
    actions = z["actions"]
    rng = random.Random(seed)
    order = list(range(len(text)))
    rng.shuffle(order)
    out = []
    for i in order[:count]:
        moving = [PARTS[p] for p in range(6) if not names[int(actions[i, p])].endswith(".rest")]
        out.append({"prompt": str(text[i]), "moving": moving, "source": "corpus"})
    return out


def cmd_prepare(a):
    rows = []
    for f in a.labelled:
        src = f.rsplit("/", 1)[-1].rsplit(".", 1)[0]
        for r in json.load(open(f)):
            rows.append({"prompt": r["prompt"], "moving": r["moving"], "source": src})
    if a.corpus:
        rows += corpus_rows(a.corpus, a.corpus_count, a.seed)
    seen = set()
    out = []
    for r in rows:
        for mirrored in (False, True):
            p = mirror_text(r["prompt"]) if mirrored else r["prompt"]
            if p.lower() in seen:
                continue
            seen.add(p.lower())
            out.append({"prompt": p, "moving": mirror_moving(r["moving"]) if mirrored else r["moving"],
                        "source": r["source"], "mirrored": mirrored})
    json.dump(out, open(a.out, "w"), indent=0)
    print(f"prepare: {len(out)} prompts ({len(rows)} labelled, with mirrors) -> {a.out}", file=sys.stderr)


# ----------------------------------------------------------------------------------------------------------
def build_model(torch, E, H, G, K):
    """E independent heads trained side by side (an ensemble; the prediction is their mean logit)."""
    nn = torch.nn

    class Head(nn.Module):
        def __init__(self):
            super().__init__()
            self.w1 = nn.Parameter(torch.randn(E, H, K) / math.sqrt(K))
            self.b1 = nn.Parameter(torch.zeros(E, H))
            self.att = nn.Parameter(torch.zeros(E, 6, H))
            self.w2 = nn.Parameter(torch.randn(E, 6, G, 2 * H + 6) / math.sqrt(2 * H + 6))
            self.b2 = nn.Parameter(torch.zeros(E, 6, G))
            self.v = nn.Parameter(torch.randn(E, 6, G) / math.sqrt(G))
            self.c = nn.Parameter(torch.zeros(E, 6))

        def forward(self, x, mask, bits):
            # x (B,T,384), mask (B,T) 1 = token, bits (B,6) or (E,B,6) -> logits (E,B,6)
            gelu = torch.nn.functional.gelu
            u = gelu(torch.einsum("btd,ehd->ebth", x, self.w1) + self.b1[:, None, None, :])   # E,B,T,H
            m = mask[None, :, :, None]
            mean = (u * m).sum(2) / m.sum(2)                                                   # E,B,H
            scores = torch.einsum("ebth,eph->ebpt", u, self.att)                               # E,B,6,T
            scores = scores.masked_fill(mask[None, :, None, :] == 0, -1e9)
            a = torch.softmax(scores, -1)
            z = torch.einsum("ebpt,ebth->ebph", a, u)                                          # E,B,6,H
            if bits.dim() == 2:
                bits = bits.expand(E, -1, -1)
            f = torch.cat([z, mean[:, :, None, :].expand(-1, -1, 6, -1), bits[:, :, None, :].expand(-1, -1, 6, -1)], -1)
            g = gelu(torch.einsum("ebpf,epgf->ebpg", f, self.w2) + self.b2[:, None])
            return (g * self.v[:, None]).sum(-1) + self.c[:, None]                            # E,B,6

    return Head()


def load_features(path):
    z = np.load(path)
    off = z["offsets"]
    tok = z["tokens"]
    seqs = [tok[off[i]:off[i + 1]] for i in range(len(off) - 1)]
    return [str(p) for p in z["prompts"]], seqs, z["labels"].astype(np.float32), z["parser"].astype(np.float32)


def batchify(torch, seqs, idx):
    T = max(len(seqs[i]) for i in idx)
    x = np.zeros((len(idx), T, seqs[idx[0]].shape[1]), np.float32)
    mask = np.zeros((len(idx), T), np.float32)
    for k, i in enumerate(idx):
        x[k, :len(seqs[i])] = seqs[i]
        mask[k, :len(seqs[i])] = 1
    return torch.from_numpy(x), torch.from_numpy(mask)


def predict(torch, model, seqs, bits, idx, bs=256):
    out = []
    with torch.no_grad():
        for s in range(0, len(idx), bs):
            b = idx[s:s + bs]
            x, mask = batchify(torch, seqs, b)
            out.append(model(x, mask, torch.from_numpy(bits[b])).mean(0).numpy())
    return np.concatenate(out) if out else np.zeros((0, 6), np.float32)


def exact(pred, labels):
    return float(np.mean(np.all(pred == labels, axis=1))) if len(labels) else float("nan")


def write_safetensors(path, tensors, meta):
    header = {"__metadata__": meta}
    blobs = []
    off = 0
    for name, arr in tensors.items():
        arr = np.ascontiguousarray(arr, dtype="<f4")
        b = arr.tobytes()
        header[name] = {"dtype": "F32", "shape": list(arr.shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def cmd_train(a):
    import torch
    torch.manual_seed(a.seed)
    torch.set_num_threads(a.threads)
    rng = np.random.default_rng(a.seed)
    prompts, seqs, labels, bits = load_features(a.features)
    meta = json.load(open(a.prepared))
    assert [m["prompt"] for m in meta] == prompts, "features and prepared list disagree"
    sources = [m["source"] for m in meta]
    mirrored = np.array([m["mirrored"] for m in meta])
    holdout = set(a.holdout.split(",")) if a.holdout else set()
    val = [i for i, s in enumerate(sources) if s in holdout]
    train = [i for i, s in enumerate(sources) if s not in holdout]
    print(f"train {len(train)} prompts, validate {len(val)} ({','.join(sorted(holdout)) or 'none'})",
          file=sys.stderr)
    # Weights per row: the labelled free-form prompts count more than the corpus's templated sentences.
    # The no-motion prompts (junk, placeholders, appearance alone) count less again: they teach "nothing here
    # moves" without teaching that every verb the head has not seen moves nothing.
    w = np.array([a.corpus_weight if s == "corpus" else a.no_motion_weight if s == "train_no_motion" else 1.0
                  for s in sources], np.float32)
    # The token states are first projected on their K leading principal axes (fitted on the training rows);
    # the projection is folded into w1 / b1 on export, so the file's head reads the 384-d states directly.
    sample = np.concatenate([seqs[i] for i in train])
    mu = sample.mean(0)
    _, _, vt = np.linalg.svd(sample[rng.choice(len(sample), min(len(sample), 60000), replace=False)] - mu,
                             full_matrices=False)
    P = vt[:a.pca].astype(np.float32)                                   # K x 384
    seqs = [((q - mu) @ P.T).astype(np.float32) for q in seqs]
    model = build_model(torch, a.ensemble, a.hidden, a.mlp, a.pca)
    opt = torch.optim.AdamW(model.parameters(), lr=a.lr, weight_decay=a.weight_decay)
    chunk = a.batch * 16
    steps = a.epochs * sum(math.ceil(min(chunk, len(train) - s0) / a.batch) for s0 in range(0, len(train), chunk))
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=a.lr, total_steps=steps, pct_start=0.1)
    bce = torch.nn.BCEWithLogitsLoss(reduction="none")
    for ep in range(a.epochs):
        model.train()
        # Batches of similar lengths (less padding): shuffle, sort chunks of 16 batches by length, shuffle batches.
        order = rng.permutation(train)
        batches = []
        for s0 in range(0, len(order), chunk):
            part = sorted(order[s0:s0 + chunk], key=lambda i: len(seqs[i]))
            batches += [part[k:k + a.batch] for k in range(0, len(part), a.batch)]
        rng.shuffle(batches)
        tot = 0.0
        for b in batches:
            b = np.array(b)
            x, mask = batchify(torch, seqs, b)
            x = torch.nn.functional.dropout(x, a.dropout)
            # The parser's bits are sometimes withheld (all 0.5) or flipped, so the head also reads the text;
            # each member sees its own noise.
            bb = np.repeat(bits[b][None], a.ensemble, 0)
            drop = rng.random(bb.shape[:2]) < a.bits_dropout
            bb[drop] = 0.5
            flip = rng.random(bb.shape) < a.bits_flip
            bb[flip] = 1 - bb[flip]
            logits = model(x, mask, torch.from_numpy(bb))
            y = torch.from_numpy(labels[b])[None].expand(a.ensemble, -1, -1)
            loss = (bce(logits, y).mean(2) * torch.from_numpy(w[b])[None]).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            tot += float(loss) * len(b)
        if val and (ep % 5 == 4 or ep == a.epochs - 1):
            model.eval()
            pv = predict(torch, model, seqs, bits, val) > 0
            print(f"epoch {ep + 1}: loss {tot / len(train):.4f}  val head {exact(pv, labels[val]):.3f}  "
                  f"parser {exact(bits[val] > 0.5, labels[val]):.3f}", file=sys.stderr)
        elif ep % 5 == 4 or ep == a.epochs - 1:
            print(f"epoch {ep + 1}: loss {tot / len(train):.4f}", file=sys.stderr)
    model.eval()
    report = {"holdout": sorted(holdout), "sets": {}}
    for subset_name, subset in [("train", train), ("validation", val)]:
        for src in sorted({sources[i] for i in subset}):
            idx = [i for i in subset if sources[i] == src and not mirrored[i]]
            if not idx:
                continue
            p = predict(torch, model, seqs, bits, idx) > 0
            report["sets"][f"{subset_name}/{src}"] = {
                "n": len(idx), "head": exact(p, labels[idx]), "parser": exact(bits[idx] > 0.5, labels[idx])}
    for k, v in report["sets"].items():
        print(f"  {k:40s} n={v['n']:5d}  parser {v['parser']:.3f}  head {v['head']:.3f}", file=sys.stderr)
    if a.misses and val:
        pv = predict(torch, model, seqs, bits, val) > 0
        for k, i in enumerate(val):
            if not np.all(pv[k] == labels[i]):
                got = [PARTS[p] for p in range(6) if pv[k][p]]
                want = [PARTS[p] for p in range(6) if labels[i][p]]
                par = [PARTS[p] for p in range(6) if bits[i][p] > 0.5]
                print(f"miss [{sources[i]}] '{prompts[i]}': head {got} parser {par} label {want}", file=sys.stderr)
    if a.report:
        json.dump(report, open(a.report, "w"), indent=1)
    if a.out:
        sd = {k: v.detach().numpy() for k, v in model.state_dict().items()}
        sd["b1"] = sd["b1"] - np.einsum("ehk,k->eh", sd["w1"], P @ mu)
        sd["w1"] = np.einsum("ehk,kd->ehd", sd["w1"], P)
        write_safetensors(a.out, {k: sd[k] for k in ("w1", "b1", "att", "w2", "b2", "v", "c")},
                          {"format": "gh-part-motion-1", "ensemble": str(a.ensemble), "hidden": str(a.hidden),
                           "mlp": str(a.mlp), "pca": str(a.pca),
                           "epochs": str(a.epochs), "seed": str(a.seed), "train_prompts": str(len(train))})
        print(f"wrote {a.out}", file=sys.stderr)
        if a.golden:
            # A few prompts' logits for the C++ check (tests/parse/part_motion_test.cpp).
            idx = list(range(0, len(prompts), max(1, len(prompts) // 16)))[:16]
            lg = predict(torch, model, seqs, bits, idx)
            json.dump([{"prompt": prompts[i], "parser": bits[i].tolist(), "logits": lg[k].tolist()}
                       for k, i in enumerate(idx)], open(a.golden, "w"), indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("prepare")
    p.add_argument("labelled", nargs="+")
    p.add_argument("--corpus", help="a `motiongen corpus` NPZ (train split)")
    p.add_argument("--corpus-count", type=int, default=3000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-o", "--out", required=True)
    t = sub.add_parser("train")
    t.add_argument("--features", required=True)
    t.add_argument("--prepared", required=True)
    t.add_argument("--holdout", default="", help="comma-separated sources kept out for validation")
    t.add_argument("--ensemble", type=int, default=5)
    t.add_argument("--pca", type=int, default=96, help="principal axes of the token states the head reads")
    t.add_argument("--hidden", type=int, default=64)
    t.add_argument("--mlp", type=int, default=64)
    t.add_argument("--epochs", type=int, default=40)
    t.add_argument("--batch", type=int, default=64)
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--weight-decay", type=float, default=1e-2)
    t.add_argument("--dropout", type=float, default=0.1)
    t.add_argument("--bits-dropout", type=float, default=0.3)
    t.add_argument("--bits-flip", type=float, default=0.05)
    t.add_argument("--corpus-weight", type=float, default=0.3)
    t.add_argument("--no-motion-weight", type=float, default=0.3)
    t.add_argument("--threads", type=int, default=2)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--out")
    t.add_argument("--report")
    t.add_argument("--golden")
    t.add_argument("--misses", action="store_true", help="print the validation rows the head gets wrong")
    a = ap.parse_args()
    {"prepare": cmd_prepare, "train": cmd_train}[a.cmd](a)


if __name__ == "__main__":
    main()
