"""The artefact store: the versioned HDF5 format and one reader and writer per kind.

``format`` is the format itself (root attributes, (kind, schema) registry, atomic writes, the
checks that turn every damaged file into one :class:`~anc_cli.store.format.ArtefactError`).
Each kind has its module, which declares its schema: ``weights``, ``trace``, ``evolution``,
``trajectory``, ``partners``. Importing this package registers every kind, so any reader
knows them all. ``world`` reads a world config from a TOML file and ``--set`` settings.

May import: the leaves, :mod:`anc_cli.sim`, :mod:`anc_cli.brain` and :mod:`anc_cli.evolve`.
"""

from anc_cli.store import (  # noqa: F401  (register kinds)
    evolution,
    partners,
    trace,
    trajectory,
    weights,
)
