"""The package's one compiled part: the n-flop's Euler substeps (anc_cli/brain/_nflop.c).
Everything else is in pyproject.toml. The extension is optional: where no C compiler is found
the build goes on without it, and the n-flops run the Python loop, which gives the same bits
(``anc --version`` says which one runs)."""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "anc_cli.brain._nflop", ["anc_cli/brain/_nflop.c"],
    # no fused multiply-add (one rounding where Python rounds twice), no fast math
    extra_compile_args=["-ffp-contract=off", "-fno-fast-math"],
    optional=True,
)])
