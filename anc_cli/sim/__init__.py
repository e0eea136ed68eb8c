"""The world: the robot universe in pymunk, its rules, and the one tick loop.

Holds the bodies and sensors (``bodies``, ``sensors``), the human's wall (``wall``), the game's
rules (``game``), the shared bump (``waveform``), the world (``world``), a human's keys per tick
(``trace``), the tick loop that every game steps through (``episode``), and the robots and
humans with no nets (``baselines``, ``bots``).

May import: the leaves (``anc_cli.config``, ``anc_cli.atomic``,
``anc_cli.numerics``, ``anc_cli.seeding``, ``anc_cli.builds``). pymunk is imported here and
nowhere else.
"""
