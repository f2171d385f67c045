"""Tiny sequences written in each dataset layout (OTB folder, UAV123, LaSOT, GOT-10k, VOT) for the
dataset and measure tests: a textured square drifting over noise, 64x48 frames."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

W, H, N = 64, 48, 8
#: the target's 0-based box per frame: 12x10, moving 2 px right a frame
BOXES = np.array([[10 + 2 * i, 12, 12, 10] for i in range(N)], float)


def frames(n: int = N) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    bg = rng.integers(0, 80, (H, W, 3), dtype=np.uint8)
    patch = rng.integers(150, 255, (10, 12, 3), dtype=np.uint8)
    out = []
    for i in range(n):
        f = bg.copy()
        x, y = int(BOXES[i, 0]), int(BOXES[i, 1])
        f[y:y + 10, x:x + 12] = patch
        out.append(f)
    return out


def write_frames(folder: Path, pattern: str = "{:08d}.jpg", n: int = N) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i, f in enumerate(frames(n), start=1):
        cv2.imwrite(str(folder / pattern.format(i)), f)


def otb_lines(boxes: np.ndarray, nan_rows=()) -> str:
    """1-based OTB lines; rows in ``nan_rows`` written NaN,NaN,NaN,NaN."""
    rows = []
    for i, (x, y, w, h) in enumerate(boxes):
        rows.append("NaN,NaN,NaN,NaN" if i in nan_rows else f"{x + 1:g},{y + 1:g},{w:g},{h:g}")
    return "\n".join(rows) + "\n"


def zero_based_lines(boxes: np.ndarray) -> str:
    return "\n".join(",".join(f"{v:g}" for v in b) for b in boxes) + "\n"


def make_otb_folder(root: Path, name: str = "CarA") -> Path:
    write_frames(root / name / "img", "{:04d}.jpg")
    (root / name / "groundtruth_rect.txt").write_text(otb_lines(BOXES))
    return root


def make_uav123(root: Path, name: str = "car1", nan_rows=(3, 4)) -> Path:
    write_frames(root / "data_seq" / "UAV123" / name, "{:06d}.jpg")
    (root / "anno" / "UAV123").mkdir(parents=True, exist_ok=True)
    (root / "anno" / "UAV123" / f"{name}.txt").write_text(otb_lines(BOXES, nan_rows))
    return root


def make_lasot(root: Path, name: str = "car-1", occluded=(3,), out_of_view=(5,)) -> Path:
    d = root / name.rsplit("-", 1)[0] / name
    write_frames(d / "img")
    (d / "groundtruth.txt").write_text(otb_lines(BOXES))
    (d / "full_occlusion.txt").write_text(",".join("1" if i in occluded else "0" for i in range(N)) + "\n")
    (d / "out_of_view.txt").write_text(",".join("1" if i in out_of_view else "0" for i in range(N)) + "\n")
    (d / "nlp.txt").write_text("a bright car\n")
    return root


def make_got10k(root: Path, name: str = "GOT-10k_Val_000001", absent=(4,), cover=None) -> Path:
    split = root / "val"
    d = split / name
    write_frames(d)
    (d / "groundtruth.txt").write_text(zero_based_lines(BOXES))
    cover = cover if cover is not None else [0 if i in absent else 8 for i in range(N)]
    (d / "absence.label").write_text("".join(f"{1 if i in absent else 0}\n" for i in range(N)))
    (d / "cover.label").write_text("".join(f"{c}\n" for c in cover))
    (d / "cut_by_image.label").write_text("0\n" * N)
    (d / "meta_info.ini").write_text(f"[METAINFO]\nobject_class: car\nresolution: ({W}, {H})\n")
    with open(split / "list.txt", "a") as fh:
        fh.write(name + "\n")
    return split


def diamond(box) -> list[float]:
    """The polygon of the diamond inscribed in ``box`` (half its area)."""
    x, y, w, h = box
    return [x + w / 2, y, x + w, y + h / 2, x + w / 2, y + h, x, y + h / 2]


def make_vot(root: Path, name: str = "car", empty=(6,)) -> Path:
    d = root / name
    write_frames(d / "color")
    lines = []
    for i, b in enumerate(BOXES):
        lines.append("0" if i in empty else ",".join(f"{v:g}" for v in diamond(b)))
    (d / "groundtruth.txt").write_text("\n".join(lines) + "\n")
    (d / "sequence").write_text(f"channels.color=color/%08d.jpg\nname={name}\nwidth={W}\nheight={H}\n")
    (root / "list.txt").write_text(name + "\n")
    return root
