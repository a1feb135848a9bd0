"""Speed benchmarks, run from the installed package: ``nonholo bench`` or
``python -m nonholo_envs.bench.vector`` (``plants``, ``crane_solve``)."""
