#!/usr/bin/env python3
"""One-off converter: Anny 0.6.2 (Apache-2.0 code, CC0 assets) -> SMPL-layout body model.

Writes data/body/anny_smpl.npz, the project's free default body model (see
data/body/README.md for the keys). CI never runs this script: its output is committed.

How to run (needs torch, anny==0.6.2, numpy, scipy; a CPU is enough, 1-3 minutes plus
the first-time anny cache build):

    HF_HUB_OFFLINE=1 python scripts/convert_anny.py [--out data/body/anny_smpl.npz]
                                                     [--samples 1200] [--seed 0]

Recipe (DESIGN.md section 4, "Body model"):
  * anny.Anny(rig="anny", topology="anny", skinning_method="lbs", facial_actions="all")
    in float64. The facial-action blendshapes are loaded only to find the face vertices;
    they stay at 0. anny's smpl/smplx topologies and wrappers are NOT used (their assets
    are non-commercial downloads).
  * rest_vertices / rest_bone_heads (anny's identity pose is not its rest pose), rotated
    from anny's Z-up frame to Y-up: (x, y, z) -> (x, z, -y). Result: metres, Y up, the
    body faces +Z, its left side is +X (SMPL convention).
  * shapes sampled with anny.shape_distribution.SimpleShapeDistribution (default:
    morphological age uniform in [0, 90] years, gender uniform).
  * each shape T-posed: upperarm01.{L,R} then lowerarm01.{L,R} rotated (minimal rotation
    about the bone head) onto +X / -X, applied with anny's own LBS weights.
  * the 104 anny bones merged into the 24 SMPL joints (merge_table below); the joint is at
    the head of the group's top bone (hand: mean of the finger2-5 knuckles; foot: mean of
    the toe roots).
  * v_template = mean T-posed shape; shapedirs = 10 unit-variance PCA components
    (beta0 > 0 = taller; for the other components the largest |entry| is positive).
  * J_regressor: per joint, non-negative least squares (rows sum to one) so that
    J_regressor @ v reproduces the merged anny joints over 80% of the shapes (the rest
    are held out for the reported error). Candidates: a ring of vertices within
    dmin + offset of the joint whose merged weight for the joint, its parent or children
    exceeds 0.1, eye/mouth/tongue cavities excluded; offset picked on a validation split.
  * weights = merged anny LBS weights; posedirs = zeros (anny has no pose correctives).
  * part_labels = argmax of merged weights mapped by the SMPL joint -> part table
    (DESIGN section 3, neck -> head); sub_labels from anny's UV segmentation (hands,
    feet) and its facial-action blendshapes (face = vertices they move).

kintree_table: int64 (2, 24); row 0 = parent index with the root's parent stored as -1
(official SMPL pickles store 4294967295 in uint32; readers should treat either as "none"),
row 1 = joint index 0..23.
"""
import argparse
import hashlib
import os
import sys
import time

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import numpy as np
import scipy.optimize
import scipy.spatial
import torch

import anny
from anny.face_segmentation import get_face_segmentation_mask
from anny.shape_distribution import SimpleShapeDistribution

SMPL_JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck",
    "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hand", "right_hand",
]
SMPL_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
PART_NAMES = ["head", "left_arm", "right_arm", "torso", "left_leg", "right_leg"]
PART_JOINTS = {  # DESIGN section 3 (LGTM partition of HumanML3D)
    "head": [12, 15], "left_arm": [13, 16, 18, 20, 22], "right_arm": [14, 17, 19, 21, 23],
    "torso": [0, 3, 6, 9], "left_leg": [1, 4, 7, 10], "right_leg": [2, 5, 8, 11],
}
LOCAL_W = 0.1  # ring vertices: merged weight of the joint, its parent and children > this
RING_OFFSETS = (0.03, 0.05, 0.08, 0.12, 0.16, 0.20, 0.25)  # metres beyond dmin
SUB_LABEL_NAMES = ["none", "left_hand", "right_hand", "face", "left_foot", "right_foot"]


def merge_table(bone_labels):
    """anny bone index -> SMPL joint index, and the anny bones giving each joint's location."""
    def side(name):
        return "left" if name.endswith(".L") else "right"

    merge = {}
    for b, name in enumerate(bone_labels):
        base = name.split(".")[0]
        if name in ("root", "pelvis.L", "pelvis.R", "spine05"):
            j = "pelvis"
        elif base in ("spine04", "spine03"):
            j = "spine1"
        elif base == "spine02":
            j = "spine2"
        elif base == "spine01":
            j = "spine3"
        elif base in ("neck01", "neck02", "neck03"):
            j = "neck"
        elif base in ("head", "eye"):
            j = "head"
        elif base in ("upperleg01", "upperleg02"):
            j = side(name) + "_hip"
        elif base in ("lowerleg01", "lowerleg02"):
            j = side(name) + "_knee"
        elif base == "foot":
            j = side(name) + "_ankle"
        elif base.startswith("toe"):
            j = side(name) + "_foot"
        elif base in ("clavicle", "shoulder01"):
            j = side(name) + "_collar"
        elif base in ("upperarm01", "upperarm02"):
            j = side(name) + "_shoulder"
        elif base in ("lowerarm01", "lowerarm02"):
            j = side(name) + "_elbow"
        elif base == "wrist" or base.startswith("metacarpal") or base.startswith("finger1-"):
            j = side(name) + "_wrist"
        elif base.startswith("finger"):
            j = side(name) + "_hand"
        else:
            raise KeyError(f"unmapped anny bone {name}")
        merge[b] = SMPL_JOINTS.index(j)

    loc = {}
    for j, name in enumerate(SMPL_JOINTS):
        s = ".L" if name.startswith("left") else ".R"
        top = {
            "pelvis": ["root"], "spine1": ["spine04"], "spine2": ["spine02"],
            "spine3": ["spine01"], "neck": ["neck01"], "head": ["head"],
        }.get(name)
        if top is None:
            kind = name.split("_", 1)[1]
            top = {
                "hip": ["upperleg01" + s], "knee": ["lowerleg01" + s], "ankle": ["foot" + s],
                "foot": [f"toe{i}-1{s}" for i in range(1, 6)],
                "collar": ["clavicle" + s], "shoulder": ["upperarm01" + s],
                "elbow": ["lowerarm01" + s], "wrist": ["wrist" + s],
                "hand": [f"finger{i}-1{s}" for i in range(2, 6)],
            }[kind]
        loc[j] = [bone_labels.index(t) for t in top]
    return merge, loc


def rot_a_to_b(a, b):
    """Minimal rotation matrix taking direction a onto direction b."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    s = np.linalg.norm(v)
    if s < 1e-12:
        return np.eye(3)
    k = v / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    ang = np.arctan2(s, c)
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


def descendants(parents, root):
    out = {root}
    for b in range(len(parents)):  # anny's bones are topologically sorted
        if parents[b] in out:
            out.add(b)
    return sorted(out)


def t_pose(verts, heads, weights, parents, idx):
    """Rotate upperarm01.* then lowerarm01.* onto +-X; returns T-posed verts and heads."""
    nb = heads.shape[0]
    T = np.tile(np.eye(4), (nb, 1, 1))
    heads = heads.copy()
    for s, sign in (("L", 1.0), ("R", -1.0)):
        target = np.array([sign, 0.0, 0.0])
        for bone, child in ((f"upperarm01.{s}", f"lowerarm01.{s}"),
                            (f"lowerarm01.{s}", f"wrist.{s}")):
            b, c = idx[bone], idx[child]
            p = heads[b].copy()
            R = rot_a_to_b(heads[c] - p, target)
            M = np.eye(4)
            M[:3, :3] = R
            M[:3, 3] = p - R @ p
            for d in descendants(parents, b):
                T[d] = M @ T[d]
                heads[d] = M[:3, :3] @ heads[d] + M[:3, 3]
    blend = np.einsum("vb,bij->vij", weights, T[:, :3, :])
    v = np.einsum("vij,vj->vi", blend[:, :, :3], verts) + blend[:, :, 3]
    return v, heads


def _nnls_simplex(A, b, lam=100.0):
    """min |A w - b| s.t. w >= 0, sum w = 1 (sum enforced by a heavy row, then renormalised)."""
    A = np.vstack([A, lam * np.ones((1, A.shape[1]))])
    b = np.concatenate([b, [lam]])
    w, _ = scipy.optimize.nnls(A, b, maxiter=100 * A.shape[1])
    return w / w.sum()


def fit_j_regressor(train_v, train_j, tmpl_v, tmpl_j, allowed, W):
    """Per joint: NNLS (non-negative, rows sum to 1) on the ring of allowed (non-cavity)
    vertices within dmin + offset of the template joint, dmin being the distance to the
    nearest such vertex. The offset is picked from RING_OFFSETS by the error on the last
    quarter of the training shapes, then the weights are refitted on all of them."""
    n_s, n_v, _ = train_v.shape
    n_fit = (3 * n_s) // 4
    cand_all = np.flatnonzero(allowed)
    tree = scipy.spatial.cKDTree(tmpl_v[cand_all])
    Jr = np.zeros((len(SMPL_JOINTS), n_v))
    chosen = []
    children = [[c for c, p in enumerate(SMPL_PARENTS) if p == j] for j in range(24)]
    for j in range(len(SMPL_JOINTS)):
        dmin, _ = tree.query(tmpl_j[j])
        near = [j] + children[j] + ([SMPL_PARENTS[j]] if SMPL_PARENTS[j] >= 0 else [])
        local = W[cand_all][:, near].sum(1) > LOCAL_W
        best = None
        for off in RING_OFFSETS:
            ball = np.array(tree.query_ball_point(tmpl_j[j], dmin + off), dtype=np.int64)
            cand = cand_all[ball[local[ball]]]
            A = train_v[:n_fit, cand, :].transpose(0, 2, 1).reshape(-1, len(cand))
            w = _nnls_simplex(A, train_j[:n_fit, j, :].ravel())
            err = np.linalg.norm(np.einsum("v,svc->sc", w, train_v[n_fit:, cand])
                                 - train_j[n_fit:, j], axis=-1).mean()
            if best is None or err < best[0] - 1e-5:  # prefer the smaller ring on ties
                best = (err, off, cand)
        _, off, cand = best
        A = train_v[:, cand, :].transpose(0, 2, 1).reshape(-1, len(cand))
        Jr[j, cand] = _nnls_simplex(A, train_j[:, j, :].ravel())
        chosen.append((off, len(cand)))
    return Jr, chosen


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--out", default=os.path.normpath(
        os.path.join(here, "..", "data", "body", "anny_smpl.npz")))
    ap.add_argument("--samples", type=int, default=1200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.time()
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    model = anny.Anny(rig="anny", topology="anny", skinning_method="lbs",
                      facial_actions="all").to(torch.float64)
    labels = list(model.bone_labels)
    parents = list(model.bone_parents)
    idx = {n: i for i, n in enumerate(labels)}
    faces = model.faces.cpu().numpy()
    if faces.shape[1] != 3:
        faces = model.get_triangular_faces().cpu().numpy()
    V = model.template_vertices.shape[0]
    W104 = model.dense_vertex_bone_weights.cpu().numpy().astype(np.float64)
    assert np.allclose(W104.sum(1), 1.0, atol=1e-6)

    # Z-up (anny) -> Y-up: (x, y, z) -> (x, z, -y)
    Ryup = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])

    # --- sample shapes ---------------------------------------------------------------
    dist = SimpleShapeDistribution(model)
    _, pheno = dist.sample(args.samples)
    verts, heads = [], []
    with torch.no_grad():
        for s in range(0, args.samples, 100):
            chunk = {k: v[s:s + 100] for k, v in pheno.items()}
            out = model(pose_parameters=None, phenotype_kwargs=chunk)
            verts.append(out["rest_vertices"].cpu().numpy())
            heads.append(out["rest_bone_heads"].cpu().numpy())
    verts = np.concatenate(verts) @ Ryup.T
    heads = np.concatenate(heads) @ Ryup.T
    N = verts.shape[0]

    merge, loc = merge_table(labels)
    Tv = np.empty_like(verts)
    Tj = np.empty((N, 24, 3))
    for s in range(N):
        Tv[s], h = t_pose(verts[s], heads[s], W104, parents, idx)
        for j in range(24):
            Tj[s, j] = h[loc[j]].mean(0)
    heights = Tv[:, :, 1].max(1) - Tv[:, :, 1].min(1)

    # --- PCA shape space ---------------------------------------------------------------
    mean = Tv.mean(0)
    X = (Tv - mean).reshape(N, -1)
    U, S, Vt = np.linalg.svd(X, full_matrices=False)
    var = S ** 2 / (N - 1)
    explained = var[:10].sum() / var.sum()
    std = np.sqrt(var[:10])
    dirs = (Vt[:10] * std[:, None]).reshape(10, V, 3)
    for k in range(10):
        if k == 0:
            up = mean + dirs[0]
            dn = mean - dirs[0]
            taller = (np.ptp(up[:, 1]) > np.ptp(dn[:, 1]))
            if not taller:
                dirs[0] *= -1
        else:
            flat = dirs[k].ravel()
            if flat[np.argmax(np.abs(flat))] < 0:
                dirs[k] *= -1
    shapedirs = dirs.transpose(1, 2, 0)  # (V, 3, 10)
    betas_all = np.einsum("sd,kd->sk", X, dirs.reshape(10, -1)) / (std ** 2)[None]
    recon = mean[None] + np.einsum("sk,vck->svc", betas_all, shapedirs)
    recon_err = np.linalg.norm(recon - Tv, axis=-1)

    # --- merged skinning weights, parts ------------------------------------------------
    W = np.zeros((V, 24))
    for b, j in merge.items():
        W[:, j] += W104[:, b]
    W /= W.sum(1, keepdims=True)
    joint_part = np.zeros(24, dtype=np.int64)
    for p, js in PART_JOINTS.items():
        joint_part[js] = PART_NAMES.index(p)
    part_labels = joint_part[W.argmax(1)].astype(np.uint8)

    # --- sub labels --------------------------------------------------------------------
    def seg_vertices(names):
        m = get_face_segmentation_mask(model, names).cpu().numpy()
        out = np.zeros(V, bool)
        out[np.unique(faces[m])] = True
        return out

    cavity = seg_vertices(["eye_back.L", "eye_front.L", "eye_back.R", "eye_front.R",
                           "eye_cavity.L", "eye_cavity.R", "mouth_cavity", "tongue"])
    bs = model.blendshapes.cpu().numpy()
    fa = [i for i, l in enumerate(model.blendshape_labels) if l.startswith("facial_action:")]
    face_move = np.abs(bs[fa]).max(axis=(0, 2)) > 1e-4
    sub = np.zeros(V, np.uint8)
    sub[face_move & (part_labels == PART_NAMES.index("head"))] = 3
    for code, seg, part in ((1, "hand.L", "left_arm"), (2, "hand.R", "right_arm"),
                            (4, "foot.L", "left_leg"), (5, "foot.R", "right_leg")):
        sub[seg_vertices([seg]) & (part_labels == PART_NAMES.index(part))] = code

    # --- J regressor -------------------------------------------------------------------
    n_train = int(N * 0.8)
    tmpl_j = Tj.mean(0)
    Jr, chosen = fit_j_regressor(Tv[:n_train], Tj[:n_train], mean, tmpl_j, ~cavity, W)
    pred = np.einsum("jv,svc->sjc", Jr, Tv)
    jerr = np.linalg.norm(pred - Tj, axis=-1) * 1000.0  # mm
    jerr_test = jerr[n_train:]
    # through the PCA (what a consumer sees): J_regressor @ (v_template + shapedirs beta)
    jerr_pca = np.linalg.norm(np.einsum("jv,svc->sjc", Jr, recon) - Tj, axis=-1) * 1000.0

    # --- convention checks -------------------------------------------------------------
    J0 = Jr @ mean
    jn = {n: i for i, n in enumerate(SMPL_JOINTS)}
    assert J0[jn["head"], 1] > J0[jn["left_ankle"], 1] + 1.0, "head must be above feet (Y up)"
    assert mean[:, 1].max() - mean[:, 1].min() > 1.0
    face_z = mean[sub == 3, 2].mean()
    back_z = mean[(part_labels == PART_NAMES.index("head")) & (sub != 3), 2].mean()
    nose = np.argmax(np.where(part_labels == 0, mean[:, 2], -np.inf))
    assert face_z > back_z and mean[nose, 2] > J0[jn["head"], 2], "body must face +Z"
    assert J0[jn["left_shoulder"], 0] > 0 and J0[jn["right_shoulder"], 0] < 0, "left = +X"
    assert J0[jn["left_hip"], 0] > 0
    for s in ("left", "right"):
        sh, wr = J0[jn[s + "_shoulder"]], J0[jn[s + "_wrist"]]
        d = (wr - sh) / np.linalg.norm(wr - sh)
        assert abs(d[0]) > 0.99, f"{s} arm not along X in the T-pose: {d}"
    assert np.all(Jr >= 0) and np.allclose(Jr.sum(1), 1.0)
    assert np.allclose(W.sum(1), 1.0)

    # label checks
    assert part_labels.max() < 6 and len(part_labels) == V  # every vertex labelled
    counts = np.bincount(part_labels, minlength=6)
    sub_counts = np.bincount(sub, minlength=6)
    lr_arm = abs(counts[1] - counts[2]) / max(counts[1], counts[2])
    lr_leg = abs(counts[4] - counts[5]) / max(counts[4], counts[5])
    pos = mean[:, 0] > 1e-4
    mtree = scipy.spatial.cKDTree(mean)
    md, mi = mtree.query(mean[pos] * np.array([-1.0, 1.0, 1.0]))
    mirror_5mm = (md < 0.005).mean()
    # mirrored labels agree?
    swap = np.array([0, 2, 1, 3, 5, 4])
    mirror_label = (swap[part_labels[pos]] == part_labels[mi]).mean()

    # --- write -------------------------------------------------------------------------
    f32 = np.float32
    kintree = np.array([SMPL_PARENTS, list(range(24))], dtype=np.int64)
    out = dict(
        v_template=mean.astype(f32),
        f=faces.astype(np.int32),
        shapedirs=shapedirs.astype(f32),
        posedirs=np.zeros((V, 3, 207), f32),
        J_regressor=Jr.astype(f32),
        weights=W.astype(f32),
        kintree_table=kintree,
        part_labels=part_labels,
        sub_labels=sub,
        sub_label_names=np.array(SUB_LABEL_NAMES),
        joint_names=np.array(SMPL_JOINTS),
        part_names=np.array(PART_NAMES),
    )
    # renormalise after the float32 cast
    out["weights"] /= out["weights"].sum(1, keepdims=True)
    out["J_regressor"] /= out["J_regressor"].sum(1, keepdims=True)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    np.savez_compressed(args.out, **out)
    sha = hashlib.sha256(open(args.out, "rb").read()).hexdigest()
    size = os.path.getsize(args.out)

    print(f"anny {anny.__version__}, torch {torch.__version__}, seed {args.seed}")
    print(f"V = {V}, F = {faces.shape[0]}, anny bones = {len(labels)}")
    print(f"samples = {N}; height (T-posed, m): min {heights.min():.3f}, "
          f"p10 {np.percentile(heights, 10):.3f}, median {np.median(heights):.3f}, "
          f"p90 {np.percentile(heights, 90):.3f}, max {heights.max():.3f}; "
          f"template height {np.ptp(mean[:, 1]):.3f}")
    print(f"variance explained by 10 betas: {100 * explained:.4f}% "
          f"(first 10 ratios: {np.round(var[:10] / var.sum(), 5).tolist()})")
    print(f"PCA reconstruction error (mm): mean {1000 * recon_err.mean():.3f}, "
          f"max {1000 * recon_err.max():.2f}")
    print(f"beta0 vs height corr: {np.corrcoef(betas_all[:, 0], heights)[0, 1]:.3f}")
    print("J_regressor rings (offset m / vertices / nonzeros): " + ", ".join(
        f"{n} {o:.2f}/{c}/{z}" for n, (o, c), z in zip(SMPL_JOINTS, chosen, (Jr > 0).sum(1))))
    print(f"joint regression error (mm), held-out {N - n_train} shapes: mean "
          f"{jerr_test.mean():.3f}, max {jerr_test.max():.3f}; train mean "
          f"{jerr[:n_train].mean():.3f}; via 10-beta PCA: mean {jerr_pca.mean():.3f}, "
          f"max {jerr_pca.max():.3f}")
    print("per-joint held-out mean error (mm): " + ", ".join(
        f"{n} {e:.2f}" for n, e in zip(SMPL_JOINTS, jerr_test.mean(0))))
    print("part vertex counts: " + ", ".join(f"{n} {c}" for n, c in zip(PART_NAMES, counts)))
    print(f"left/right difference: arms {100 * lr_arm:.2f}%, legs {100 * lr_leg:.2f}%")
    print("sub-label counts: " + ", ".join(f"{c}:{n} {k}" for c, (n, k) in
                                           enumerate(zip(SUB_LABEL_NAMES, sub_counts))))
    print(f"every vertex labelled: {len(part_labels) == V and part_labels.max() < 6}")
    print(f"mirror symmetry: {100 * mirror_5mm:.2f}% of x>0 vertices have a mirror within "
          f"5 mm (median {1000 * np.median(md):.3f} mm, max {1000 * md.max():.2f} mm); "
          f"mirrored part labels agree for {100 * mirror_label:.2f}%")
    print(f"template joints (m): pelvis {np.round(J0[0], 4).tolist()}, head "
          f"{np.round(J0[15], 4).tolist()}, left_shoulder {np.round(J0[16], 4).tolist()}")
    print(f"wrote {args.out}: {size} bytes, sha256 {sha}")
    print(f"time {time.time() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
