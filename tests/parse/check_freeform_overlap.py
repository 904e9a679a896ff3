"""Checks that no free-form prompt (tests/parse/freeform_prompts.json) shares a sentence with the action
inventory (data/motion/actions.json): neither the whole motion nor any clause of it, after lower-casing,
possessives -> "the", the subject dropped and verbs reduced to their base form, equals an inventory phrasing
(train, held-out, "with" and composition phrasings, both sides).  usage: check_freeform_overlap.py [REPO]"""
import json
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "."
inv = json.load(open(root + "/data/motion/actions.json"))
prompts = json.load(open(root + "/tests/parse/freeform_prompts.json"))
forms = {}
for base, fs in inv["verbs"].items():
    forms[base] = base
    for f in fs:
        if f not in ("left", "right"):  # "leave" → "left" is a side word here
            forms[f] = base
poss = {"his", "her", "their", "your", "its", "my"}


def norm(words):
    return " ".join("the" if w in poss else forms.get(w, w) for w in words)


phrasings = set()
for entry in inv["primitives"] + inv["compositions"]:
    for key in ("phrasings", "heldout_phrasings", "with_phrasings", "both_with_phrasings"):
        for t in entry.get(key, []):
            for side, other in (("left", "right"), ("right", "left")):
                s = t.replace("{side}", side).replace("{other}", other).replace("{poss}", "the")
                phrasings.add(norm(s.lower().split()))

bad = 0
for row in prompts:
    words = re.findall(r"[a-z'-]+|[,;.]", row["prompt"].lower())
    start = next((i for i, w in enumerate(words) if w in forms), 0)
    motion = words[start:]
    pieces = [motion]
    cur = []
    for w in motion:
        if w in {",", ";", ".", "and", "while", "but", "with", "then"}:
            pieces.append(cur)
            cur = []
        else:
            cur.append(w)
    pieces.append(cur)
    for piece in pieces:
        text = norm([w for w in piece if w not in {",", ";", "."}])
        if text and text in phrasings:
            print(f"shared: {row['prompt']!r} has the inventory phrasing {text!r}")
            bad += 1
print(f"{len(prompts)} prompts, {bad} share a sentence with the inventory")
sys.exit(1 if bad else 0)
