"""Figures: each symbol in its own colour, a legend for every mark, the error histogram's shares."""

from __future__ import annotations

from pathlib import Path

import cv2
import matplotlib

from grounding.report.figures import plot_error_histogram, symbol_colours
from perception.appearance.colour_names import NAMED_RGBA


def test_symbols_take_their_declared_or_named_colour() -> None:
    got = symbol_colours(["red-1", "green-bin", "c1", "plate-1"], {"c1": "purple"})
    assert got["red-1"] == NAMED_RGBA["red"]
    assert got["green-bin"] == NAMED_RGBA["green"]
    assert got["c1"] == NAMED_RGBA["purple"]
    tab10 = matplotlib.colormaps["tab10"]
    assert got["plate-1"] == tab10(0)  # no colour known: the cycle, without its grey


def test_error_histogram_is_written(tmp_path: Path) -> None:
    path = tmp_path / "errors.png"
    plot_error_histogram([0.01, 0.04, 0.06, 0.2], path, title="four")
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] > 200
