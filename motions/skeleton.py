"""Which BVH joint is which of our keypoints, without a joint map: names *and* hierarchy.

Every common naming (Biovision/classic, CMU, Mixamo, HumanIK/MotionBuilder, Motive, Rokoko, Xsens MVN,
LAFAN1/Ubisoft, SFU, SMPL-style) names the hands and marks the side; the hierarchy does the rest:

* a joint's **name tokens**: namespaces (``mixamorig:``, ``Skeleton_``, ``Bip01``) dropped, camel case
  and separators split, lower case; the **side** from left/right/L/R prefixes or suffixes (Motive's
  ``LUArm`` as well as ``Left_Arm``, ``l_elbow``, ``ArmL``);
* the **wrist** of each side: the joint nearest the root whose tokens say hand or wrist (so
  ``RightHandIndex1`` is a finger, not the hand);
* the **elbow** and the **shoulder** are the wrist's parent and grandparent, skipping twist/roll joints:
  a joint's BVH origin is where it rotates, so the upper-arm joint sits at the shoulder whether it is
  called Arm, UpperArm, Shoulder (Biovision, under a Collar) or UArm — the structure decides, not the
  word "shoulder";
* the **chest** is where the two arms meet (their lowest common ancestor), the **pelvis** the root (or
  the first joint that branches into legs and spine), the **head** the joint named head (else the end
  of the chest's remaining branch), the **neck** its parent, the **spine** a joint between pelvis and
  chest;
* the **index tip** the End Site below the index finger (else below the hand); legs by their names
  (thigh/upleg, leg/shin/knee, foot/ankle, toe) or, without them, by their chain from the pelvis.

:func:`detect_joint_map` returns the map in the joint-map format (``keypoint: joint`` or
``joint/end``) and the reasons, or raises :class:`BVHError` (re-exported as ``motions.bvh.BVHError``) listing the joints and what
is missing. :func:`detect_up_and_scale` reads the up axis and the units from frame 0.
"""

from __future__ import annotations

import re

import numpy as np

REQUIRED_ROLES = ("pelvis", "chest", "head", "right_shoulder", "right_elbow", "right_wrist",
                  "left_shoulder", "left_elbow", "left_wrist")
"""The keypoints a BVH import cannot do without (legs, spine, neck and fingertips are optional)."""


class BVHError(ValueError):
    """A BVH file cannot be read or does not map onto the humanoid."""


NAMESPACES = {"mixamorig", "bip01", "bip001", "bip", "character1", "character", "skeleton", "armature", "jnt",
              "joint", "bone", "def", "rig", "mvn", "actor", "sk", "c"}
"""Tokens that are a rig's prefix, not part of a joint's name."""
LEFT, RIGHT = {"left", "l", "lt", "lft"}, {"right", "r", "rt", "rgt"}
TWIST = {"twist", "roll", "tw"}
HAND = {"hand", "wrist"}
HEAD = {"head"}
INDEX = {"index", "pointer", "finger1", "indexfinger"}
LEG_WORDS = {
    "hip": {"upleg", "thigh", "upperleg", "hip", "uleg"},
    "knee": {"leg", "knee", "shin", "calf", "lowerleg", "loleg", "lleg", "shank"},
    "ankle": {"foot", "ankle"},
    "toe": {"toe", "toebase", "ball", "toes"},
}


def tokens(name: str) -> tuple[str | None, list[str]]:
    """(side or None, lower-case word tokens without namespaces or the side) of a joint name."""
    base = re.split(r"[:|]", name)[-1]
    while "_" in base and base.split("_", 1)[0].lower() in NAMESPACES:  # Skeleton_LUArm, Bip01_L_Hand
        base = base.split("_", 1)[1]
    side = None
    motive = re.match(r"^([LR])([A-Z][a-z]|[A-Z]{2})", base)  # Motive's LUArm, RHand; not "Leg", "Root"
    if motive and not re.match(r"^(LeftArm|RightArm)", base):
        side = "left" if motive.group(1) == "L" else "right"
        base = base[1:]
    parts = re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+", base)
    words = [p.lower() for p in parts]
    out = []
    for i, w in enumerate(words):
        if w in NAMESPACES and i < len(words) - 1:
            continue
        if w in LEFT and side is None:
            side = "left"
            continue
        if w in RIGHT and side is None:
            side = "right"
            continue
        out.append(w)
    joined = "".join(out)  # "upleg", "forearm", "toebase" spelled as one word or two
    return side, out + ([joined] if len(out) > 1 else [])


class _Tree:
    def __init__(self, joints):
        self.joints = joints
        self.names = [j.name for j in joints]
        self.parent = [j.parent for j in joints]
        self.children = [[] for _ in joints]
        for i, p in enumerate(self.parent):
            if p >= 0:
                self.children[p].append(i)
        self.info = [tokens(n) for n in self.names]

    def depth(self, i: int) -> int:
        d = 0
        while self.parent[i] >= 0:
            i, d = self.parent[i], d + 1
        return d

    def ancestors(self, i: int) -> list[int]:
        out = []
        while self.parent[i] >= 0:
            i = self.parent[i]
            out.append(i)
        return out

    def descendants(self, i: int) -> list[int]:
        out, stack = [], list(self.children[i])
        while stack:
            j = stack.pop()
            out.append(j)
            stack.extend(self.children[j])
        return out

    def up_skipping_twist(self, i: int) -> int:
        """The parent of ``i``, past any twist/roll joints."""
        p = self.parent[i]
        while p >= 0 and TWIST & set(self.info[p][1]):
            p = self.parent[p]
        return p

    def has(self, i: int, words: set) -> bool:
        return bool(words & set(self.info[i][1]))


def _end_below(tree: _Tree, i: int) -> str | None:
    """``joint/end`` of the deepest End Site in the subtree of ``i`` (``i``'s own if it has one)."""
    best, best_depth = None, -1
    for j in [i] + tree.descendants(i):
        if tree.joints[j].end_offset is not None and tree.depth(j) > best_depth:
            best, best_depth = j, tree.depth(j)
    return f"{tree.names[best]}/end" if best is not None else None


def detect_joint_map(bvh, where: str = "BVH") -> tuple[dict[str, str], list[str]]:
    """({keypoint: joint or 'joint/end'}, how each required one was found) for a BVH skeleton."""
    tree = _Tree(bvh.joints)
    found: dict[str, str] = {}
    notes: list[str] = []
    wrists = {}
    for side in ("right", "left"):
        cands = [i for i, (s, w) in enumerate(tree.info) if s == side and HAND & set(w)]
        if cands:
            wrists[side] = min(cands, key=tree.depth)
    for side, w in wrists.items():
        elbow = tree.up_skipping_twist(w)
        shoulder = tree.up_skipping_twist(elbow) if elbow >= 0 else -1
        if elbow < 0 or shoulder < 0:
            continue
        found[f"{side}_wrist"], found[f"{side}_elbow"] = tree.names[w], tree.names[elbow]
        found[f"{side}_shoulder"] = tree.names[shoulder]
        index = [j for j in tree.descendants(w) if tree.has(j, INDEX)]
        tip = _end_below(tree, min(index, key=tree.depth)) if index else _end_below(tree, w)
        if tip:
            found[f"{side}_index_tip"] = tip
    if len(wrists) == 2 and all(f"{s}_shoulder" in found for s in ("right", "left")):
        r = tree.names.index(found["right_shoulder"])
        l_ = tree.names.index(found["left_shoulder"])
        common = [a for a in tree.ancestors(r) if a in set(tree.ancestors(l_))]
        if common:
            chest = common[0]
            found["chest"] = tree.names[chest]
            pelvis = 0
            while len(tree.children[pelvis]) == 1 and pelvis != chest:  # a "Reference" root above the hips
                pelvis = tree.children[pelvis][0]
            found["pelvis"] = tree.names[pelvis]
            between = [a for a in tree.ancestors(chest) if a != pelvis and pelvis in tree.ancestors(a)]
            if between:
                found["spine"] = tree.names[between[len(between) // 2]]
            arms = {tree.names.index(found[f"{s}_shoulder"]) for s in ("right", "left")}
            heads = [i for i in tree.descendants(chest) if tree.has(i, HEAD) and tree.info[i][0] is None]
            if heads:
                head = min(heads, key=tree.depth)
            else:  # the end of the chest's branch that holds neither arm
                rest = [c for c in tree.children[chest] if not (arms & set(tree.descendants(c)) | ({c} & arms))]
                head = max((j for c in rest for j in [c] + tree.descendants(c)), key=tree.depth, default=-1)
            if head >= 0:
                found["head"] = tree.names[head]
                neck = tree.parent[head]
                if neck not in (chest, -1):
                    found["neck"] = tree.names[neck]
            _legs(tree, pelvis, chest, found)
    missing = [r for r in REQUIRED_ROLES if r not in found]
    if missing:
        raise BVHError(f"{where}: cannot tell {', '.join(missing)} in this skeleton (joints: {tree.names}). "
                       "Pass --map MAP.yaml with keypoint: joint lines.")
    notes.append("wrists: the joints nearest the root named hand/wrist; elbows and shoulders: their parent and "
                 "grandparent (twist joints skipped); chest: where the arms meet; pelvis: the root")
    return found, notes


def _legs(tree: _Tree, pelvis: int, chest: int, found: dict) -> None:
    """Hip, knee, ankle and toe per side: by name where the rig names them, else by the chain."""
    spine_side = {c for c in tree.children[pelvis] if chest in tree.descendants(c) or c == chest}
    for side in ("right", "left"):
        starts = [c for c in tree.children[pelvis] if c not in spine_side and tree.info[c][0] == side]
        if not starts:
            continue
        chain = [starts[0]]
        while tree.children[chain[-1]] and len(chain) < 8:
            nxt = [c for c in tree.children[chain[-1]] if not tree.has(c, TWIST)] or tree.children[chain[-1]]
            chain.append(nxt[0])
        named = {}
        for key, words in LEG_WORDS.items():
            hits = [j for j in chain if tree.has(j, words) and j not in named.values()]
            if hits:
                named[key] = hits[0]
        order = ["hip", "knee", "ankle", "toe"]
        if len(named) < 3:  # names do not say: the chain's first four joints
            named = dict(zip(order, [j for j in chain if not tree.has(j, TWIST)]))
        for key in order:
            if key in named:
                found[f"{side}_{key}"] = tree.names[named[key]]


def detect_up_and_scale(points0: dict[str, np.ndarray]) -> tuple[str, float, str]:
    """(up axis 'y' or 'z', file units → metres, a sentence saying why) from frame-0 positions of the
    pelvis, head and every joint (``points0``: {name: (3,)}; ``head`` and ``pelvis`` keys required)."""
    rise = points0["head"] - points0["pelvis"]
    axis = int(np.argmax(np.abs(rise)))
    if axis == 0 or rise[axis] <= 0:
        raise BVHError(f"cannot tell the up axis: the head is not above the pelvis along y or z "
                       f"(head − pelvis = {np.round(rise, 3).tolist()}); pass --up")
    up = "xyz"[axis]
    heights = np.array([p[axis] for p in points0.values()])
    height = float(points0["head"][axis] - heights.min())
    for low, high, scale, unit in ((1.0, 3.0, 1.0, "metres"), (100.0, 300.0, 0.01, "centimetres"),
                                   (40.0, 100.0, 0.0254, "inches"), (1000.0, 3000.0, 0.001, "millimetres")):
        if low <= height <= high:
            return up, scale, f"up {up} (the head is above the pelvis along it); units {unit} " \
                              f"(head height {height:.3g} file units)"
    raise BVHError(f"cannot tell the units: the head is {height:.3g} file units above the lowest joint "
                   "(expected 1–3 m, 100–300 cm, 40–100 in or 1000–3000 mm); pass --scale")
