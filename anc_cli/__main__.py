"""``python -m anc_cli`` runs the ``anc`` command."""

from anc_cli.cli import main

main()
