"""The browser game (``anc serve``): people play the coconut dance in a web page beside a robot,
and each game is saved as a ``trace`` artefact that evolution and replay read.

The server plays the game, not the browser: one :class:`anc_cli.web.session.PlaySession` per
connection steps a :class:`anc_cli.stages.record.LiveGame` at the control rate by a clock that
does not drift, with the keys the page says are held; the page only draws the frames it is sent
and sends keys. ``session`` and ``protocol`` hold that logic with no web library (tested without
a server); ``app`` is the Starlette app (routes, the websocket, the token and Origin checks);
``server`` starts uvicorn.

May import: the leaves, :mod:`anc_cli.sim`, :mod:`anc_cli.brain`, :mod:`anc_cli.evolve`,
:mod:`anc_cli.store`, :mod:`anc_cli.view` and :mod:`anc_cli.stages`. starlette and uvicorn are
imported here and nowhere else.
"""
