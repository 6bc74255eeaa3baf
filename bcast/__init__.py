"""bcast: verified-theory toolkit for broadcast control of multi-robot systems.

The console command ``bcast`` (see :mod:`bcast.cli`) reaches every part:
``check`` (theory/), ``simulate`` and ``bench`` (sim/), ``proofs``
(proofs_checks/) and ``repro`` (paper_repro/).
"""
__version__ = "0.1.0"
