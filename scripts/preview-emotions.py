#!/usr/bin/env python3
"""Contact sheet of the eight basic emotions at intensity 1 on the MakeHuman test head
(shared/faces), posed by DynaFeX's CPU face rig and drawn with matplotlib (flat-shaded front
view, painter's order). A preview of the deformation until the wgpu renderer exists.

Run by hand: `python3 scripts/preview-emotions.py` (needs matplotlib and numpy: pip install
matplotlib); writes docs/emotions-makehuman.png.
"""
import pathlib
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
HEAD = ROOT.parent / "shared" / "faces" / "makehuman_head"
EMOTIONS = ["joy", "sadness", "anger", "fear", "disgust", "surprise", "trust", "anticipation"]
COLOURS = {"eye_l": (0.9, 0.9, 0.95), "eye_r": (0.9, 0.9, 0.95), "teeth_upper": (1, 1, 0.9),
           "teeth_lower": (1, 1, 0.9), "tongue": (0.8, 0.3, 0.3)}


def load(path):
    v, f, g, group = [], [], [], None
    for line in open(path):
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f "):
            f.append([int(x.split("/")[0]) - 1 for x in line.split()[1:4]])
            g.append(group)
    return np.array(v), np.array(f), g


def draw(ax, path, title):
    v, f, g = load(path)
    tris = v[f]
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-12
    light = np.clip(n @ np.array([0.3, 0.4, 0.85]), 0, 1)
    order = [i for i in np.argsort(tris[:, :, 2].mean(1)) if n[i, 2] > 0]
    cols = [tuple(c * (0.25 + 0.75 * light[i]) for c in COLOURS.get(g[i], (0.85, 0.65, 0.55))) for i in order]
    ax.add_collection(PolyCollection(tris[order][:, :, :2], facecolors=cols, edgecolors="none"))
    ax.set_xlim(-0.55, 0.55)
    ax.set_ylim(6.35, 7.75)
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.axis("off")


def main() -> int:
    binary = ROOT / "target" / "release" / "dynafex"
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    fig, axs = plt.subplots(2, 4, figsize=(16, 9))
    with tempfile.TemporaryDirectory() as tmp:
        for ax, emotion in zip(axs.flat, EMOTIONS):
            out = pathlib.Path(tmp) / f"{emotion}.obj"
            subprocess.run([str(binary), "face-pose", str(HEAD / "makehuman_head.obj"), "--map",
                            str(HEAD / "makehuman_head.fp.json"), "--emotion", emotion, "-o", str(out)],
                           check=True, stdout=subprocess.DEVNULL)
            draw(ax, out, emotion)
    target = ROOT / "docs" / "emotions-makehuman.png"
    target.parent.mkdir(exist_ok=True)
    plt.savefig(target, dpi=60, bbox_inches="tight")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
