"""Views with no rich: what a picture shows, drawn as Braille or as a GIF, and the keyboard.

``scene`` (one tick's geometry, from a world or a trajectory row), ``canvas`` (Braille),
``gif`` (Pillow frames), ``keys`` (terminal bytes -> keys held -> the human's action) and
``terminal`` (reading keys without blocking).

It sits below the stages, which use it: the live game (:mod:`anc_cli.stages.record`) reads the
held keys through :mod:`anc_cli.view.keys`.

May import: the leaves and :mod:`anc_cli.sim`.
"""
