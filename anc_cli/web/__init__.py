"""The browser game (``anc serve``): people play the coconut dance in a web page beside a robot,
and each game is saved as a ``trace`` artefact that evolution and replay read.

The server plays the game, not the browser: one :class:`anc_cli.web.session.PlaySession` per
game steps a :class:`anc_cli.stages.record.LiveGame` at the control rate by the one pacing of
every live game (:class:`anc_cli.stages.record.Ticker`), with the keys the page says are held;
the page only draws the frames it is sent and sends keys. ``partners`` loads the robots once,
at start-up (found by their hash, wherever the server starts); ``session``, ``protocol``,
``recordings``, ``studying`` and ``runtime`` (participants, their cookie, the cap on games at
once) hold that logic with no web library (tested without a server); ``settings`` is what the
server was asked and how its worker processes get it (a file only its user reads); ``app`` is
the Starlette app (routes, the websocket, the token and Origin checks); ``server`` starts
uvicorn and supervises its worker processes.

May import: the leaves, :mod:`anc_cli.sim`, :mod:`anc_cli.brain`, :mod:`anc_cli.evolve`,
:mod:`anc_cli.store`, :mod:`anc_cli.view`, :mod:`anc_cli.stages` and :mod:`anc_cli.learn` (the
lineages of ``--learn``, which ``learning`` hands games and asks for robots). starlette and
uvicorn are imported here and nowhere else.
"""
