"""The package's compiled parts, each the twin of a Python loop: the n-flop's Euler substeps
(anc_cli/brain/_nflop.c), the nets' forward pass (anc_cli/brain/_mlp.c), the touch readings
(anc_cli/sim/_sensors.c), a tick's chipmunk calls (anc_cli/sim/_physics.c) and the ordered
matrix product (anc_cli/_numerics.c). Everything else is in pyproject.toml. All are optional:
where no C compiler is found the build goes on without them, and the Python loops run, which
give the same bits (``anc --version`` says which ones run)."""

from setuptools import Extension, setup

# no fused multiply-add (one rounding where Python rounds twice), no fast math
EXACT = ["-ffp-contract=off", "-fno-fast-math"]

setup(ext_modules=[
    Extension("anc_cli.brain._nflop", ["anc_cli/brain/_nflop.c"], extra_compile_args=EXACT,
              optional=True),
    Extension("anc_cli.brain._mlp", ["anc_cli/brain/_mlp.c"], extra_compile_args=EXACT,
              depends=["anc_cli/_doubles.h"], optional=True),
    Extension("anc_cli.sim._sensors", ["anc_cli/sim/_sensors.c"], extra_compile_args=EXACT,
              depends=["anc_cli/_doubles.h"], optional=True),
    Extension("anc_cli.sim._physics", ["anc_cli/sim/_physics.c"], extra_compile_args=EXACT,
              optional=True),
    Extension("anc_cli._numerics", ["anc_cli/_numerics.c"], extra_compile_args=EXACT,
              depends=["anc_cli/_doubles.h"], optional=True),
])
