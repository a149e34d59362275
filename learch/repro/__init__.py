"""The reproduction of the paper's experiments, its figures, and the benchmark.

Top of the library: may import every other folder of :mod:`learch` (never the CLI or the app).
"""
