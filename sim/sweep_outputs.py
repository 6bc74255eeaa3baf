"""What ``bcast sweep --out DIR`` and ``bcast design --out DIR`` write, published together.

- sweep: ``sweep.csv`` (the table), ``sweep.json`` (the same with the inputs and
  methods) and ``heatmap.<format>`` (:func:`bcast.sim.sweep_figures.heatmap`) when
  there is an axis to map;
- design: ``design.json`` and ``design.<format>`` (the search,
  :func:`bcast.sim.sweep_figures.design_figure`).

The file lists are functions of the figure format, so the destination is checked
for exactly these names before anything runs (:func:`bcast.files.check_out_dir`).
"""
from __future__ import annotations

import json
import os

from bcast.files import StagedOutput
from bcast.sim.outputs import figure_format

__all__ = ["design_files", "sweep_files", "write_design", "write_sweep"]


def sweep_files(format: str = "png", heatmap: bool = True) -> tuple[str, ...]:
    """The files of ``sweep --out`` in publishing order (the heatmap only when one is drawn)."""
    figure_format(format)
    return ((f"heatmap.{format}",) if heatmap else ()) + ("sweep.csv", "sweep.json")


def design_files(format: str = "png") -> tuple[str, ...]:
    """The files of ``design --out`` in publishing order."""
    figure_format(format)
    return (f"design.{format}", "design.json")


def write_sweep(result, out, files, *, format: str = "png") -> None:
    """``files`` (:func:`sweep_files`) of a SweepResult into ``out``; the heatmap over
    ``result.figure_options`` (x, y, metric)."""
    from bcast.sim.sweep_figures import heatmap

    with StagedOutput(out, files) as staging:
        if files[0].startswith("heatmap."):
            with open(os.path.join(staging, files[0]), "wb") as handle:
                heatmap(result, handle, format=format, **result.figure_options)
        with open(os.path.join(staging, "sweep.csv"), "w", encoding="utf-8", newline="") as handle:
            handle.write(result.csv_text())
        with open(os.path.join(staging, "sweep.json"), "w", encoding="utf-8") as handle:
            json.dump(result.to_dict(), handle, allow_nan=False, indent=1)
            handle.write("\n")


def write_design(result, out, files, *, format: str = "png") -> None:
    """``files`` (:func:`design_files`) of a DesignResult into ``out``."""
    from bcast.sim.sweep_figures import design_figure

    with StagedOutput(out, files) as staging:
        with open(os.path.join(staging, files[0]), "wb") as handle:
            design_figure(result, handle, format)
        with open(os.path.join(staging, "design.json"), "w", encoding="utf-8") as handle:
            json.dump(result.to_dict(), handle, allow_nan=False, indent=1)
            handle.write("\n")
