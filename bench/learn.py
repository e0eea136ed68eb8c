"""``anc serve --learn`` with scripted players: does the robot learn from the person beside it?

    python bench/learn.py [--start artefacts/evolved-high-partners.h5] [--habits low]
                          [--players 2] [--games 4] [--seconds 20] [--at-once 1]
                          [--no-learn] [--learn-workers 2] [--evaluations N] [--quick]

Starts ``anc serve --controller START --learn`` in its own process (127.0.0.1, a free port, a
folder of its own), then plays each player's games one after another on one websocket (one
participant), as a scripted person of the paper's habits would: ``low`` (experiment 2: squeeze,
release, then nothing) or ``high`` (experiment 1: rolls bulges up the wall), the habits drawn
from the player's seed (1, 2, ...), the bot acting on what each frame shows (the squeeze, the
release), as :mod:`anc_cli.sim.bots` does in the simulator. ``--at-once K`` plays K players at
a time. Measured, per player: each game's outcome, the ball's top height and the robot's wave
amount, the robot version it was played beside; over all: the wait from a game's end to the
next one's first frame (p50, p95), the share of games n+1 played beside a robot learnt from
games 1..n, the tick interval p99 (the worst game's) and the games saved. Prints a line per
player, then

    learn on|off: games 1-2 won A/B, games 7-10 won C/D (each player's: ...), wait p50 X s
    p95 Y s, renewed R %, tick interval p99 Z ms, games saved S/T

``--json FILE`` writes every game's numbers (for the docs' learning-curve figure).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import websockets

from anc_cli.config import WorldConfig
from anc_cli.seeding import bot_stream
from anc_cli.sim.bots import BOTS

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Foot:
    compression_m: float

    def compression(self, cfg: WorldConfig) -> float:
        return self.compression_m


@dataclass
class FrameWorld:
    """What a bot reads of the world, from the frame the page was sent."""

    time: float
    tick: int
    released: bool
    release_tick: int | None
    foot: Foot


def keys_of(action) -> list[str]:
    return (["left"] if action.move < 0 else ["right"] if action.move > 0 else []) + \
        (["up"] if action.bend > 0 else ["down"] if action.bend < 0 else [])


async def one_game(ws, bot_name: str, seed: int, cfg: WorldConfig, learn: bool) -> dict:
    """One game on ``ws`` by a bot of ``seed``'s habits; the server's over, and with
    ``learn`` its learning message after it (without --learn the server sends none: the game
    ends at over)."""
    bot = BOTS[bot_name](cfg, bot_stream(seed))
    await ws.send(json.dumps({"type": "start"}))
    release_tick, last, robot, over = None, None, None, None
    async for text in ws:
        message = json.loads(text)
        kind = message["type"]
        if kind == "world":
            robot = message.get("robot")
        elif kind == "frame":
            if message["released"] and release_tick is None:
                release_tick = message["tick"]
            world = FrameWorld(message["t"], message["tick"], message["released"],
                               release_tick, Foot(message["squeeze_cm"] / 100))
            action, release = bot.act(world)
            keys = keys_of(action)
            if keys != last:
                await ws.send(json.dumps({"type": "keys", "held": keys}))
                last = keys
            if release:
                await ws.send(json.dumps({"type": "release"}))
        elif kind == "ping":
            await ws.send(json.dumps({"type": "pong", "id": message["id"]}))
        elif kind == "over":
            over = message
            if not learn:
                return {"over": over, "learning": None, "robot": robot}
        elif kind == "learning":
            return {"over": over, "learning": message, "robot": robot}
        elif kind == "error":
            raise RuntimeError(message["message"])
    raise RuntimeError("the connection closed before the game's end")


async def one_player(url: str, origin: str, bot: str, seed: int, games: int,
                     learn: bool) -> tuple[str, list[dict]]:
    """A player's games on one websocket (one participant): their id and each game."""
    cfg = WorldConfig()
    played = []
    async with websockets.connect(url, origin=origin, max_size=2**20) as ws:
        hello = json.loads(await ws.recv())
        assert hello["type"] == "hello", hello
        for _ in range(games):
            played.append(await one_game(ws, bot, seed, cfg, learn))
    return hello["player"], played


def quick_start(folder: Path) -> Path:
    """A start robot for --quick where make all's are not built: two mutants of the live
    preset on the shipped passive trace, with the golden nets."""
    start = folder / "start" / "evolved-start.h5"
    golden = ROOT / "tests" / "golden"
    subprocess.run([sys.executable, "-m", "anc_cli", "evolve", "--trace",
                    str(ROOT / "traces" / "low.h5"), "--weights-dir", str(golden),
                    "--preset", "live", "--evaluations", "2", "--workers", "1", "--quiet",
                    "--out", str(start)], check=True)
    return start


def evaluations_spent(folder: Path) -> int:
    """The mutants every learning job evaluated (each job's artefact as it ended)."""
    from anc_cli.store.evolution import read_evolution

    return sum(read_evolution(job).state.evaluations
               for job in (folder / "learning").glob("*/job-*.h5"))


def lineage_numbers(folder: Path) -> dict[str, dict]:
    """Every lineage the server kept, by participant."""
    found = {}
    for index in (folder / "learning").glob("*/lineage.json"):
        data = json.loads(index.read_text())
        found[data["participant"]] = data
    return found


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--start", type=Path, default=ROOT / "artefacts" /
                        "evolved-high-partners.h5")
    parser.add_argument("--habits", choices=sorted(BOTS), default="low")
    # (make bench's run, about 3 min: docs/playing.md gives the long runs' options)
    parser.add_argument("--players", type=int, default=2)
    parser.add_argument("--games", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--at-once", type=int, default=1)
    parser.add_argument("--no-learn", action="store_true")
    parser.add_argument("--learn-workers", type=int, default=2)
    parser.add_argument("--evaluations", type=int, default=None)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--quick", action="store_true",
                        help="1 player, 2 games of 3 s, 4 mutants a job: the same code path")
    args = parser.parse_args(argv)
    if args.quick:
        args.players, args.games, args.seconds, args.evaluations = 1, 2, 3.0, 4
    learn = not args.no_learn
    folder = Path(tempfile.mkdtemp(prefix="anc-learn-bench-"))
    if args.quick and not args.start.is_file():  # (a fresh clone: no make all's robots)
        args.start = quick_start(folder)
    options = ["--learn", "--learn-workers", str(args.learn_workers)] if learn else []
    if learn and args.evaluations:
        options += ["--learn-evaluations", str(args.evaluations)]
    server = subprocess.Popen([sys.executable, "-m", "anc_cli", "serve", "--port", "0",
                               "--seconds", str(args.seconds), "--out-dir", str(folder),
                               "--controller", str(args.start), "--workers", "1", *options],
                              stdout=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline()
        if not line.startswith("anc serve: playing at"):
            raise RuntimeError(f"anc serve did not start: {line!r}")
        url = line.split()[4]
        origin, ws_url = url.rstrip("/"), url.replace("http://", "ws://") + "ws"
        seeds = list(range(args.first_seed, args.first_seed + args.players))

        async def everyone() -> list[tuple[str, list[dict]]]:
            results: list[tuple[str, list[dict]]] = []
            for at in range(0, len(seeds), args.at_once):
                batch = seeds[at:at + args.at_once]
                results += await asyncio.gather(*(one_player(ws_url, origin, args.habits, s,
                                                             args.games, learn)
                                                  for s in batch))
            return results

        began = time.monotonic()
        players = asyncio.run(everyone())
        args.elapsed_s = time.monotonic() - began
    finally:
        server.terminate()
        server.wait(timeout=60)
    report(args, learn, folder, seeds, players)


def report(args, learn: bool, folder: Path, seeds: list[int],
           players: list[tuple[str, list[dict]]]) -> None:
    lineages = lineage_numbers(folder) if learn else {}
    rows, waits, renewed, renewable, p99s = [], [], 0, 0, []
    early = late = early_n = late_n = 0
    for seed, (participant, games) in zip(seeds, players, strict=True):
        outcomes = [g["over"]["outcome"] for g in games]
        p99s += [g["over"]["tick_interval_ms"]["p99"] for g in games]
        curve = games[-1]["learning"]["games"] if learn and games[-1]["learning"] else []
        versions = [c["robot"] for c in curve]
        heights = [c["top_height_m"] for c in curve]
        waves = [c["wave_activity"] for c in curve]
        early += sum(o == "won" for o in outcomes[:2])
        early_n += len(outcomes[:2])
        late += sum(o == "won" for o in outcomes[6:10])
        late_n += len(outcomes[6:10])
        lineage = lineages.get(participant)
        if lineage is not None:
            robots = {r["version"]: r for r in lineage["robots"]}
            for n, game in enumerate(lineage["games"][1:], start=1):
                renewable += 1
                learnt = robots[game["robot"]]["learnt_from"]
                renewed += bool(learnt) and learnt[-1] == n
                if game["wait_s"] is not None:
                    waits.append(game["wait_s"])
        rows.append({"seed": seed, "outcomes": outcomes, "robots": versions,
                     "top_height_m": heights, "wave_activity": waves})
        print(f"player {seed}: " + " ".join("W" if o == "won" else "." if o is None else "l"
                                           for o in outcomes)
              + (f"  robots {versions}  wave {[round(w, 2) for w in waves]}" if learn else ""))
    saved = len(list(folder.glob("*.h5")))
    spent = evaluations_spent(folder)
    wait = (f"wait p50 {np.percentile(waits, 50):.2f} s p95 {np.percentile(waits, 95):.2f} s, "
            if waits else "")
    share = f"renewed {100 * renewed / renewable:.0f} %, " if renewable else ""
    print(f"learn {'on' if learn else 'off'} ({args.habits}): games 1-2 won {early}/{early_n}, "
          f"games 7-10 won {late}/{late_n}, {wait}{share}tick interval p99 {max(p99s):.1f} ms, "
          f"games saved {saved}/{sum(len(g) for _, g in players)}"
          + (f", learning jobs evaluated {spent} mutants in {args.elapsed_s:.0f} s "
             f"({spent / args.elapsed_s:.2f} a second)" if learn else ""))
    if args.json is not None:
        args.json.write_text(json.dumps({"learn": learn, "habits": args.habits,
                                         "players": rows}, indent=1))


if __name__ == "__main__":
    main()
