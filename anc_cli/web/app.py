"""The Starlette app of ``anc serve``: the page, its static files, the partners, and the
websocket on which the server plays each game (:class:`Connection`).

Routes: ``/`` (the game's page), ``/static/...`` (its script and style, shipped in the package:
Starlette's StaticFiles refuses any path that leaves its folder), ``/api/partners``, ``/ws`` (a
game), and ``/replay`` with ``/api/recordings[/ID]`` (a trajectory or a game, played back).
With a token every request and websocket must carry it (``?token=`` once, then the cookie the
page is given); the websocket also checks that its Origin is this server.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.requests import HTTPConnection, Request
from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from anc_cli.store.format import ArtefactError
from anc_cli.store.study import Condition, Study, read_study
from anc_cli.web.protocol import BadMessage, RateLimit, parse
from anc_cli.web.recordings import describe, listing, recording
from anc_cli.web.session import COUNTDOWN_S, Partner, PlaySession, Ticker
from anc_cli.web.studying import Progress, partner_of

STATIC = Path(__file__).parent / "static"
COOKIE = "anc_token"
PING_EVERY_S = 1.0


@dataclass
class ServeSettings:
    """What ``anc serve`` was asked: where games go, who the partners are, the game's length,
    the instruction shown, and the token every request must carry (None: none needed)."""

    out_dir: Path
    partners: list[Partner]
    fixed: Partner | None = None  # every game beside this partner (no choice on the page)
    seconds: float = 20.0
    instruction: str = ""
    token: str | None = None
    countdown_s: int = COUNTDOWN_S  # s of countdown before a game (the tests take 0)
    robots: Path | None = None  # its trajectories are /replay's, beside the games
    study_file: Path | None = None  # a study (anc_cli.store.study): its conditions fix the
    study: Study | None = None  # partners and instructions, its record is in out_dir
    games_saved: list[Path] = field(default_factory=list)  # (this process's, for the tests)


SETTINGS_ENV = "ANC_SERVE_SETTINGS"  # how a server's worker processes are given its settings


def settings_to_json(settings: ServeSettings) -> str:
    """``settings`` for a worker process (:func:`app_from_environment`)."""
    def partner(p: Partner | None):
        return None if p is None else [p.id, p.name, None if p.artefact is None
                                       else str(p.artefact), p.baseline]

    return json.dumps({"out_dir": str(settings.out_dir),
                       "partners": [partner(p) for p in settings.partners],
                       "fixed": partner(settings.fixed), "seconds": settings.seconds,
                       "instruction": settings.instruction, "token": settings.token,
                       "countdown_s": settings.countdown_s,
                       "robots": None if settings.robots is None else str(settings.robots),
                       "study_file": None if settings.study_file is None
                       else str(settings.study_file)})


def app_from_environment() -> Starlette:
    """The app of a worker process of ``anc serve --workers N`` (uvicorn's factory), from the
    settings its server put in :data:`SETTINGS_ENV`. The worker dies with the server, however
    the server dies (a game it finished is already saved)."""
    from anc_cli.evolve.worker import die_with

    given = json.loads(os.environ[SETTINGS_ENV])

    def partner(fields):
        return None if fields is None else Partner(fields[0], fields[1], None if fields[2]
                                                   is None else Path(fields[2]), fields[3])

    die_with(os.getppid(), default_sigterm=False)  # (SIGTERM: uvicorn's graceful stop)
    study_file = None if given["study_file"] is None else Path(given["study_file"])
    return make_app(ServeSettings(
        out_dir=Path(given["out_dir"]), partners=[partner(p) for p in given["partners"]],
        fixed=partner(given["fixed"]), seconds=given["seconds"],
        instruction=given["instruction"], token=given["token"],
        countdown_s=given["countdown_s"], study_file=study_file,
        robots=None if given["robots"] is None else Path(given["robots"]),
        study=None if study_file is None else read_study(study_file)))


def make_app(settings: ServeSettings) -> Starlette:
    """The app serving ``settings``' games."""

    async def index(request: Request) -> Response:
        response = FileResponse(STATIC / "index.html")
        if settings.token is not None:  # the page's later requests carry it as a cookie
            response.set_cookie(COOKIE, settings.token, httponly=True, samesite="strict")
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
        await Connection(websocket, settings).run()

    routes = [Route("/", index), Route("/api/partners", partners),
              Route("/replay", replay_page), Route("/api/recordings", recordings_list),
              Route("/api/recordings/{key}", one_recording),
              WebSocketRoute("/ws", play), Mount("/static", StaticFiles(directory=STATIC))]
    gate = [Middleware(TokenGate, token=settings.token)] if settings.token else []
    return Starlette(routes=routes, middleware=gate)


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
    """One page's websocket: its player id, then its games, one at a time."""

    def __init__(self, websocket: WebSocket, settings: ServeSettings) -> None:
        self.websocket, self.settings = websocket, settings
        self.player = f"p{secrets.token_hex(4)}"  # the server's id: nothing personal asked
        self.session: PlaySession | None = None
        self.game: asyncio.Task | None = None
        self.limit = RateLimit()
        self.dropped = 0
        self.pings: dict[int, float] = {}  # unanswered pings: their send times
        self.ping_count = 0
        self.progress = None if settings.study is None else \
            Progress(settings.study, settings.out_dir, self.player)
        self.playing: tuple[Condition, int] | None = None  # (a study's) condition and game

    async def run(self) -> None:
        await self.send({"type": "hello", "player": self.player, **_offered(self.settings)})
        try:
            while True:
                await self._handle(await self.websocket.receive_text())
        except (WebSocketDisconnect, RuntimeError):
            pass  # the page went away (a RuntimeError: it closed as we read)
        finally:
            if self.game is not None and not self.game.done():
                self.game.cancel()  # the game's own finally saves it, unfinished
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
        elif session is not None and kind == "pong" and message["id"] in self.pings:
            sent = self.pings.pop(message["id"])
            session.record.round_trips_ms.append(round(1000 * (time.monotonic() - sent), 2))

    def _drop(self) -> None:
        self.dropped += 1
        if self.session is not None:
            self.session.record.dropped_messages += 1

    async def _start(self, partner_id: str | None) -> None:
        if self.game is not None and not self.game.done():
            await self.send({"type": "error", "message": "a game is under way"})
            return
        settings, instruction = self.settings, self.settings.instruction
        if self.progress is not None:  # a study: its next condition fixes partner and words
            await asyncio.to_thread(self.progress.register)
            self.playing = self.progress.next_game()
            if self.playing is None:
                await self.send(self.progress.describe_next())
                return
            partner, instruction = partner_of(self.playing[0]), self.playing[0].instruction
        else:
            partner = self._partner(partner_id)
        if partner is None:
            self._drop()
            await self.send({"type": "error", "message": "no such partner"})
            return
        self.session = await asyncio.to_thread(
            PlaySession, partner, settings.seconds, settings.out_dir, self.player, instruction)
        self.session.record.dropped_messages = self.dropped
        self.game = asyncio.create_task(self._play(self.session))

    def _partner(self, partner_id: str | None) -> Partner | None:
        if self.settings.fixed is not None:
            return self.settings.fixed
        return next((p for p in self.settings.partners if p.id == partner_id), None)

    async def _play(self, session: PlaySession) -> None:
        """The countdown, then the game's ticks at the control rate, then the save."""
        loop = asyncio.get_running_loop()
        ticker: Ticker | None = None
        finished = False
        try:
            await self.send({"type": "world", **session.world_info(),
                             "partner": session.record.partner.describe()})
            for left in range(self.settings.countdown_s, 0, -1):
                await self.send({"type": "countdown", "seconds": left})
                await asyncio.sleep(1.0)
            ticker = Ticker(loop.time(), session.cfg.control_dt)
            next_ping = loop.time()
            while not session.over:
                wait = ticker.wait(loop.time())
                if wait > 0:
                    await asyncio.sleep(wait)
                ticker.tick(loop.time())
                session.step()
                await self.send(session.frame())
                if loop.time() >= next_ping:
                    next_ping += PING_EVERY_S
                    await self._ping()
            finished = True
        finally:
            if not finished:  # (cancelled: the page went, or the server stops) saved at once
                self._saved(session, session.save(False, ticker), False, ticker)
        saved = await asyncio.to_thread(session.save, True, ticker)
        await asyncio.to_thread(self._saved, session, saved, True, ticker)
        await self.send({"type": "over", "outcome": session.played(True, ticker)["outcome"],
                         "saved": saved.name if saved else None, "ticks": ticker.ticks,
                         "late_ticks": ticker.late, "tick_interval_ms": ticker.interval_ms()})
        if self.progress is not None:
            await self.send(self.progress.describe_next())

    def _saved(self, session: PlaySession, path: Path | None, finished: bool,
               ticker: Ticker | None) -> None:
        """Keep a saved game's path, and in a study its row in the record."""
        if path is None:
            return
        self.settings.games_saved.append(path)
        if self.progress is not None and self.playing is not None:
            condition, game = self.playing
            self.progress.saved(condition, game, path, session.played(finished, ticker))

    async def _ping(self) -> None:
        """A ping the page answers at once: its round trip is kept with the game."""
        self.ping_count += 1
        self.pings[self.ping_count] = time.monotonic()
        await self.send({"type": "ping", "id": self.ping_count})
