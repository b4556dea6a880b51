"""Helpers of the command-line tests: read the CSVs and PNGs the command line writes.
(The fixtures that run it are in ``cli_fixtures.py``.)"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by the command line, as float arrays."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    data = np.array([[float(v) for v in row] for row in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(header)}


def csv_header(path: Path) -> list[str]:
    with open(path, encoding="utf-8") as f:
        return f.readline().strip().split(",")


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) of a PNG, decoding it with matplotlib."""
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4), f"{path}: not an RGB(A) image, shape {img.shape}"
    assert float(np.std(img[..., :3])) > 0.01, f"{path}: the image is blank"
    return img.shape[1], img.shape[0]
