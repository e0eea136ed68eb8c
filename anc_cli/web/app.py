"""The Starlette app of ``anc serve``: the page, its static files, the partners, and the
websocket on which the server plays each game (:class:`Connection`).

Routes: ``/`` (the game's page), ``/static/...`` (its script and style, shipped in the package:
Starlette's StaticFiles refuses any path that leaves its folder), ``/api/partners``, ``/ws`` (a
game), and ``/replay`` with ``/api/recordings[/ID]`` (a trajectory or a game, played back).
With a token every request and websocket must carry it (``?token=`` once, then the cookie the
page is given); the websocket also checks that its Origin is this server. The page is given a
signed participant cookie (:mod:`anc_cli.web.runtime`): a reload is the same participant.

Nothing that writes a file runs on the event loop: a game is saved, and its study row written,
in one thread call that a cancel (the page gone, the server stopping) waits for and never cuts
(:func:`save_game`): every game is kept with its row, or neither is.
"""

from __future__ import annotations

import asyncio
import dataclasses
import itertools
import json
import logging
import math
import secrets
import tempfile
import time
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.requests import HTTPConnection, Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from anc_cli.learn.lineage import Robot
from anc_cli.stages.record import Ticker
from anc_cli.store.format import ArtefactError
from anc_cli.store.study import Condition
from anc_cli.web import runtime
from anc_cli.web.learning import hand_game, learning_news, learning_partner
from anc_cli.web.partners import Partner
from anc_cli.web.protocol import BadMessage, RateLimit, parse
from anc_cli.web.recordings import describe, listing, recording
from anc_cli.web.session import GameLink, PlaySession, save_game
from anc_cli.web.settings import ServeSettings
from anc_cli.web.studying import Progress, study_done

STATIC = Path(__file__).parent / "static"
COOKIE = "anc_token"
PARTICIPANT_COOKIE = "anc_participant"
PING_EVERY_S = 1.0
LOG = logging.getLogger("anc.serve")


def make_app(settings: ServeSettings) -> Starlette:
    """The app serving ``settings``' games."""
    if settings.runtime_dir is None:
        settings.runtime_dir = Path(tempfile.mkdtemp(prefix="anc-serve-"))

    async def index(request: Request) -> Response:
        response = FileResponse(STATIC / "index.html")
        if settings.token is not None:  # the page's later requests carry it as a cookie
            response.set_cookie(COOKIE, settings.token, httponly=True, samesite="strict")
        known = runtime.participant_of(request.cookies.get(PARTICIPANT_COOKIE), settings.secret)
        if known is None or await asyncio.to_thread(study_done, settings.study,
                                                    settings.out_dir, known):
            # a new participant (a browser session's cookie: it goes when the browser closes)
            response.set_cookie(PARTICIPANT_COOKIE,
                                runtime.signed(runtime.new_participant(), settings.secret),
                                httponly=True, samesite="strict")
        return response

    async def partners(request: Request) -> Response:
        return JSONResponse(_offered(settings))

    async def replay_page(request: Request) -> Response:
        return FileResponse(STATIC / "replay.html")

    async def recordings_list(request: Request) -> Response:
        found = await asyncio.to_thread(listing, settings.robots, settings.out_dir)
        return JSONResponse({"recordings": await asyncio.to_thread(describe, found)})

    async def one_recording(request: Request) -> Response:
        found = await asyncio.to_thread(listing, settings.robots, settings.out_dir)
        path = found.get(request.path_params["key"])  # only what the server listed
        if path is None:
            return PlainTextResponse("no such recording", status_code=404)
        try:
            return JSONResponse(await asyncio.to_thread(recording, path))
        except ArtefactError as err:
            return PlainTextResponse(str(err), status_code=422)

    async def play(websocket: WebSocket) -> None:
        if not _same_origin(websocket):
            await websocket.close(code=1008)  # before accept: the handshake gets 403
            return
        await websocket.accept()
        slot = runtime.take_slot(settings.runtime_dir, settings.max_games)
        if slot is None:  # the games under way keep their rate
            await _refuse(websocket, "full", "The server is full: try again in a minute.")
            return
        try:
            participant = runtime.participant_of(websocket.cookies.get(PARTICIPANT_COOKIE),
                                                 settings.secret) or runtime.new_participant()
            held = await runtime.wait_for_participant(settings.runtime_dir, participant)
            if held is None:
                await _refuse(websocket, "refused", "This participant is playing in another "
                              "tab or window: play on there, or close it and reload here.")
                return
            try:
                await Connection(websocket, settings, participant).run()
            finally:
                held.release()
        finally:
            slot.release()

    routes = [Route("/", index), Route("/api/partners", partners),
              Route("/replay", replay_page), Route("/api/recordings", recordings_list),
              Route("/api/recordings/{key}", one_recording),
              WebSocketRoute("/ws", play), Mount("/static", StaticFiles(directory=STATIC))]
    gate = [Middleware(TokenGate, token=settings.token)] if settings.token else []
    return Starlette(routes=routes, middleware=gate)


async def _refuse(websocket: WebSocket, kind: str, message: str) -> None:
    """Say why this page cannot play (its first message), then close."""
    try:
        await websocket.send_text(json.dumps({"type": kind, "message": message}))
        await websocket.close(code=1013 if kind == "full" else 1008)
    except (WebSocketDisconnect, RuntimeError):
        pass  # (it went first)


def _offered(settings: ServeSettings) -> dict[str, Any]:
    study = settings.study
    chosen = [settings.fixed] if settings.fixed is not None else settings.partners
    offered = {"partners": [] if study else [p.describe() for p in chosen],
               "fixed": settings.fixed is not None or study is not None,
               "seconds": settings.seconds, "instruction": settings.instruction}
    if study is not None:
        offered["study"] = {"name": study.name, "intro": study.intro,
                            "conditions": len(study.conditions),
                            "games_per_condition": study.games_per_condition}
    return offered


def _same_origin(websocket: WebSocket) -> bool:
    """The handshake's Origin is this server's own (a page elsewhere cannot play here)."""
    origin, host = websocket.headers.get("origin"), websocket.headers.get("host")
    return origin is not None and host is not None and origin in (f"http://{host}",
                                                                  f"https://{host}")


class TokenGate:
    """ASGI middleware: a request or websocket without the token (``?token=`` or the cookie)
    gets 403."""

    def __init__(self, app, token: str) -> None:
        self.app, self.token = app, token

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] in ("http", "websocket") and not self._carries(scope):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            await PlainTextResponse("403: this server needs its token (the URL it printed)",
                                    status_code=403)(scope, receive, send)
            return
        await self.app(scope, receive, send)

    def _carries(self, scope) -> bool:
        connection = HTTPConnection(scope)  # (a request or a websocket's handshake)
        given = connection.query_params.get("token") or connection.cookies.get(COOKIE) or ""
        return secrets.compare_digest(given.encode(), self.token.encode())


class Connection:
    """One page's websocket: its participant, then their games, one at a time."""

    def __init__(self, websocket: WebSocket, settings: ServeSettings, player: str) -> None:
        self.websocket, self.settings = websocket, settings
        self.player = player  # the server's id: nothing personal asked
        self.session: PlaySession | None = None
        self.link: GameLink | None = None
        self.game: asyncio.Task | None = None
        self.limit = RateLimit()
        self.dropped = 0  # the connection's, between games too
        self.ping_ids = itertools.count(1)  # unique over the connection's games
        self.progress = None if settings.study is None else \
            Progress(settings.study, settings.out_dir, self.player)
        self.playing: tuple[Condition, int] | None = None  # (a study's) condition and game
        self.robot: Robot | None = None  # (--learn) the lineage's robot of the game
        self.waited_s = 0.0  # (--learn) the countdown's seconds spent choosing it
        self.ended_at: float | None = None  # when the last game's outcome was sent

    async def run(self) -> None:
        await self.send({"type": "hello", "player": self.player, **_offered(self.settings)})
        if self.progress is not None and await asyncio.to_thread(self.progress.resume) \
                and self.progress.played:
            await self.send(self.progress.describe_next())  # a returning participant
        try:
            while True:
                await self._handle(await self.websocket.receive_text())
        except (WebSocketDisconnect, RuntimeError):
            pass  # the page went away (a RuntimeError: it closed as we read)
        finally:
            if self.game is not None and not self.game.done():
                self.game.cancel()  # the game's own path saves it, unfinished
            if self.game is not None:
                await asyncio.gather(self.game, return_exceptions=True)
            if self.progress is not None:
                await asyncio.to_thread(self.progress.close)

    async def send(self, message: dict[str, Any]) -> None:
        await self.websocket.send_text(json.dumps(message, separators=(",", ":")))

    async def _handle(self, text: str) -> None:
        if not self.limit.allow(time.monotonic()):
            self._drop()
            return
        try:
            message = parse(text)
        except BadMessage:
            self._drop()
            return
        kind, session = message["type"], self.session
        if kind == "start":
            await self._start(message.get("partner"))
        elif session is not None and kind == "keys":
            session.hold(message["held"])
        elif session is not None and kind == "release":
            session.release()
        elif kind == "answers":
            await self._answers(message["ratings"])
        elif session is not None and kind == "pong" and self.link is not None:
            trip = self.link.pong(message["id"], time.monotonic())
            if trip is not None:
                session.record.round_trips_ms.append(trip)

    def _drop(self) -> None:
        self.dropped += 1
        if self.session is not None and self.game is not None and not self.game.done():
            self.session.record.dropped_messages += 1

    async def _start(self, partner_id: str | None) -> None:
        if self.game is not None and not self.game.done():
            await self.send({"type": "error", "message": "a game is under way"})
            return
        settings, instruction = self.settings, self.settings.instruction
        if self.progress is not None:  # a study: its next condition fixes partner and words
            await asyncio.to_thread(self.progress.register)
            if self.progress.pending() is not None:  # (its questions come first)
                await self.send(self.progress.describe_next())
                return
            self.playing = self.progress.next_game()
            if self.playing is None:
                await self.send(self.progress.describe_next())
                return
            condition = self.playing[0]
            partner, instruction = settings.study_partners[condition.name], condition.instruction
        else:
            partner = self._partner(partner_id)
        if partner is None:
            self._drop()
            await self.send({"type": "error", "message": "no such partner"})
            return
        partner = await self._learning(partner)
        self.session = await asyncio.to_thread(
            PlaySession, partner, settings.seconds, settings.out_dir, self.player, instruction)
        self.link = GameLink(self.ping_ids)
        self.game = asyncio.create_task(self._play(self.session, self.link))
        self.game.add_done_callback(self._ended)

    async def _countdown(self, seconds: float) -> None:
        """The countdown's messages, one a whole second left, for ``seconds`` s in all."""
        while seconds > 0:
            await self.send({"type": "countdown", "seconds": math.ceil(seconds)})
            step = seconds - (math.ceil(seconds) - 1)  # (to the next whole second)
            await asyncio.sleep(step)
            seconds -= step

    async def _answers(self, ratings: list[int]) -> None:
        """A study's participant rates the questions of the condition they played through."""
        if self.progress is None or (self.game is not None and not self.game.done()):
            self._drop()
            return
        try:
            await asyncio.to_thread(self.progress.answer, ratings)
        except ValueError as err:
            self._drop()
            await self.send({"type": "error", "message": str(err)})
            return
        await self.send(self.progress.describe_next())

    async def _learning(self, partner: Partner) -> Partner:
        """With --learn (or a learning condition), the lineage's robot in ``partner``'s place
        (a probe game: the frozen start robot). The countdown's first seconds are given to
        a running job's first checkpoint (``waited_s``: the rest of it follows), so the
        next game goes on from the games just played without a longer wait."""
        self.robot, self.waited_s, learner = None, 0.0, self.settings.learner
        condition = None if self.playing is None else self.playing[0]
        if learner is None or (condition is not None and not condition.learn):
            return partner
        began, countdown = time.monotonic(), self.settings.countdown_s
        if countdown:
            await self.send({"type": "countdown", "seconds": countdown})
        partner, self.robot = await asyncio.to_thread(learning_partner, learner,
                                                      self._lineage_name(), partner,
                                                      max(0.0, countdown - 0.5))
        self.waited_s = min(float(countdown), time.monotonic() - began)
        if condition is not None and condition.probe_every and self.robot is not None and \
                (self.playing[1] + 1) % condition.probe_every == 0:
            partner, self.robot = self.settings.study_partners[condition.name], \
                dataclasses.replace(self.robot, version=0, learnt_from=[])
        return partner

    def _lineage_name(self) -> str:
        condition = None if self.playing is None else self.playing[0]
        return self.player if condition is None else f"{self.player}-{condition.name}"

    def _partner(self, partner_id: str | None) -> Partner | None:
        if self.settings.fixed is not None:
            return self.settings.fixed
        return next((p for p in self.settings.partners if p.id == partner_id), None)

    def _ended(self, game: asyncio.Task) -> None:
        """A game task that failed: one line in the log, and the page's connection closed
        (its game saved first, by its own path)."""
        if game.cancelled() or game.exception() is None:
            return
        error = game.exception()
        if isinstance(error, (WebSocketDisconnect, RuntimeError, ConnectionError)):
            return  # the page went while a frame was sent: the receive loop ends too
        LOG.error("anc serve: the game of %s stopped: %s: %s", self.player,
                  type(error).__name__, error)
        asyncio.ensure_future(self._close())

    async def _close(self) -> None:
        try:
            await self.websocket.close(code=1011)
        except (WebSocketDisconnect, RuntimeError):
            pass

    async def _play(self, session: PlaySession, link: GameLink) -> None:
        """The countdown, then the game's ticks at the control rate, then the save: on one
        path whether the game finished or was cut (:func:`save_game`)."""
        loop = asyncio.get_running_loop()
        ticker: Ticker | None = None
        finished = False
        try:
            await self.send({"type": "world", **session.world_info(),
                             "partner": session.record.partner.describe(),
                             "robot": None if self.robot is None else self.robot.label()})
            await self._countdown(self.settings.countdown_s - self.waited_s)
            ticker = Ticker(loop.time(), session.cfg.control_dt)
            next_ping = loop.time()
            while not session.over:
                wait = ticker.wait(loop.time())
                if wait > 0:
                    await asyncio.sleep(wait)
                ticker.tick(loop.time())
                if session.world.tick == 0 and self.ended_at is not None:
                    session.record.wait_s = round(time.monotonic() - self.ended_at, 3)
                session.step()
                await self.send(session.frame())
                if loop.time() >= next_ping:
                    next_ping += PING_EVERY_S
                    await self.send({"type": "ping", "id": link.ping(time.monotonic())})
            finished = True
        finally:
            saved = await save_game(session, finished, ticker,
                                    lambda path: self._saved(session, path, finished, ticker))
        await self.send({"type": "over", "outcome": session.played(True, ticker)["outcome"],
                         "saved": saved.name if saved else None, "ticks": ticker.ticks,
                         "late_ticks": ticker.late, "tick_interval_ms": ticker.interval_ms()})
        self.ended_at = time.monotonic()
        if self.robot is not None:
            await self.send(await asyncio.to_thread(learning_news, self.settings.learner,
                                                    self._lineage_name(), self.robot))
        if self.progress is not None:
            await self.send(self.progress.describe_next())

    def _saved(self, session: PlaySession, path: Path, finished: bool,
               ticker: Ticker | None) -> None:
        """Keep a saved game's path, and in a study its row in the record (in the saving
        thread: :func:`save_game`)."""
        self.settings.games_saved.append(path)
        if self.progress is not None and self.playing is not None:
            condition, game = self.playing
            self.progress.saved(condition, game, path, session.played(finished, ticker))
        if self.robot is not None:
            hand_game(self.settings.learner, self._lineage_name(), session, path, self.robot,
                      finished)
