"""All hypothesis strategies of the suite, in one module.

Each strategy builds valid inputs by construction (gains that meet C4, states
away from singular points, expressions inside the parser's grammar, ...), so
tests never filter their way to validity.  Sections are owned by topic; add to
your section only.
"""
from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

# ---------------------------------------------------------------- parser / expressions

# ---------------------------------------------------------------- gains / perturbations

# ---------------------------------------------------------------- simulation

# ---------------------------------------------------------------- proof checks
