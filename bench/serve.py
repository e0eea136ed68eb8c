"""``anc serve`` under load: N scripted players on websockets at once, on loopback.

    python bench/serve.py [--players 20] [--seconds 30] [--max-games N]

Starts ``anc serve`` in its own process (127.0.0.1, a free port, a folder of its own), then
plays N games at once from this process, each as a busy person would (squeeze, release, roll
bulges), answering the server's pings. Measured: the interval between the frames each player
receives (the server sends one a tick, 60 a second: 16.7 ms apart), the server's late ticks
(more than a tick behind its deadline), the interval between its ticks (each game's 99th
percentile, the worst game's printed), the games saved, and whether each saved game replays
to the outcome it records (``anc replay --baseline straight``). With ``--max-games N`` the
server takes N pages at once and tells the others it is full (their first message). Prints

    players N: tick interval p99 X ms (...), late ticks X %, games saved K/M, replaying ...,
    told full F
"""

from __future__ import annotations

import argparse
import asyncio
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import websockets

from anc_cli.sim.baselines import make_baseline
from anc_cli.sim.episode import play_trace
from anc_cli.store.format import read_artefact
from anc_cli.store.trace import read_trace

BUSY_PLAN = ((0.3, ["left"]), (0.9, []), (2.0, "release"), (2.3, ["up"]), (4.5, []),
             (4.8, ["up"]), (7.0, []), (7.2, ["up"]))  # (s into the game, keys or release)


async def player(url: str, origin: str, seed: int) -> dict:
    """One scripted game; its frames' arrival times and the server's last message."""
    rng = np.random.default_rng(seed)
    plan = [(at + rng.uniform(0, 0.2), keys) for at, keys in BUSY_PLAN]
    arrivals: list[float] = []
    async with websockets.connect(url, origin=origin, max_size=2**20) as ws:
        if json.loads(await ws.recv())["type"] == "full":  # (else: hello)
            return {"arrivals": arrivals, "over": None, "full": True}
        await ws.send(json.dumps({"type": "start", "partner": "baseline:straight"}))
        began = None
        async for text in ws:
            message = json.loads(text)
            if message["type"] == "frame":
                now = time.monotonic()
                arrivals.append(now)
                began = began or now
                while plan and now - began >= plan[0][0]:
                    _, keys = plan.pop(0)
                    await ws.send(json.dumps({"type": "release"} if keys == "release"
                                             else {"type": "keys", "held": keys}))
            elif message["type"] == "ping":
                await ws.send(json.dumps({"type": "pong", "id": message["id"]}))
            elif message["type"] == "over":
                return {"arrivals": arrivals, "over": message, "full": False}
    return {"arrivals": arrivals, "over": None, "full": False}


def replays_exactly(path: Path) -> bool:
    """The saved game beside straight gives the outcome the game recorded."""
    trace, played = read_trace(path), read_artefact(path).meta["played"]
    result = play_trace(trace, make_baseline("straight", trace.world))
    return result.outcome == played["outcome"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--players", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--max-games", type=int, default=None,
                        help="the server's --max-games (default: its own)")
    parser.add_argument("--quick", action="store_true",
                        help="2 players, 2-s games: the same code path (the tests)")
    args = parser.parse_args(argv)
    if args.quick:
        args.players, args.seconds = 2, 2.0
    folder = Path(tempfile.mkdtemp(prefix="anc-serve-bench-"))
    cap = [] if args.max_games is None else ["--max-games", str(args.max_games)]
    server = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                               "--seconds", str(args.seconds), "--out-dir", str(folder), *cap],
                              stdout=subprocess.PIPE, text=True)
    try:
        url = server.stdout.readline().split()[4]
        origin = url.rstrip("/")
        ws_url = url.replace("http://", "ws://") + "ws"

        async def everyone():
            return await asyncio.gather(*(player(ws_url, origin, k)
                                          for k in range(args.players)))

        games = asyncio.run(everyone())
    finally:
        server.terminate()
        server.wait(timeout=30)
    over = [g["over"] for g in games if g["over"]]
    arrivals = np.concatenate([np.diff(g["arrivals"]) for g in games if len(g["arrivals"]) > 1])
    ticks, late = sum(o["ticks"] for o in over), sum(o["late_ticks"] for o in over)
    tick_p99 = max(o["tick_interval_ms"]["p99"] for o in over)  # the worst game's
    saved = sorted(folder.glob("*.h5"))
    exact = sum(replays_exactly(path) for path in saved)
    full = sum(g["full"] for g in games)
    print(f"players {args.players}: tick interval p99 {tick_p99:.1f} ms (the worst game's; "
          f"frames as received: p99 {1000 * np.percentile(arrivals, 99):.1f} ms, max "
          f"{1000 * arrivals.max():.1f}), late ticks {100 * late / max(ticks, 1):.2f} %, "
          f"games saved {len(saved)}/{args.players - full}, replaying exactly "
          f"{exact}/{len(saved)}, told full {full}")


if __name__ == "__main__":
    main()
