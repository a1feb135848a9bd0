"""``nonholo benchmark``: learned against analytic controllers over tasks, action modes,
algorithms and training seeds, run on Ray and reported with rliable's statistics.

:mod:`agents.benchmark.spec` reads a spec, :mod:`agents.benchmark.run` runs its cells
(resumable) and :mod:`agents.benchmark.report` aggregates the held-out episodes.  Needs the
``benchmark`` extra: ``pip install -e ".[benchmark]"``.
"""

from agents.benchmark.spec import BenchmarkSpec, load_spec, parse_spec

__all__ = ["BenchmarkSpec", "load_spec", "parse_spec"]
