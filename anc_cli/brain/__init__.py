"""The brain: the controller's nets and n-flops, their training, the genome and the controller.

Holds the sigmoid MLP and its trainer (``mlp``, ``training``), the n-flop (``nflop``), the four
pretrained nets with their recipes and bars (``timing``, ``wave``, ``position``, ``presence``;
the sensor nets learn from ``contacts``), the chromosome's gene layout (``genome``) and the
autonomous neural controller (``controller``). No file I/O: weights are read and written in
:mod:`anc_cli.store`.

May import: the leaves and :mod:`anc_cli.sim`.
"""
