"""
The paper's Figures 4-9
=======================

``bcast repro`` recomputes the paper's figures beside its tables; here with ``quick=True`` (small
run counts: the same experiments, smaller samples). Figures 4-7 are role assignment (eq. (6),
Table 1's set-up), 8-9 consensus (eq. (21)); each figure's title says what it shows and which
reading it rests on.
"""
import tempfile
from pathlib import Path

import matplotlib.image
from matplotlib.figure import Figure

import bcast

out = Path(tempfile.mkdtemp()) / "repro"
results = bcast.repro(out, quick=True)
print(next(line for line in (out / "report.md").read_text().splitlines() if line.startswith("- Table 2")))


# %%
# These are the files ``repro`` wrote, shown as they are, pixel for pixel.
def shown(path):
    """The PNG at ``path`` on a figure of its own size."""
    image = matplotlib.image.imread(path)
    figure = Figure(figsize=(image.shape[1] / 100, image.shape[0] / 100), dpi=100)
    axes = figure.add_axes((0, 0, 1, 1))
    axes.imshow(image)
    axes.set_axis_off()
    return figure


figures = {name: shown(out / f"{name}.png") for name in ("fig4", "fig5", "fig6", "fig7", "fig8", "fig9")}
