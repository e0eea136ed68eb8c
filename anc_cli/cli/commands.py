"""The ``anc`` commands: each parses, calls one or two library functions, prints."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from anc_cli.brain.controller import NETS
from anc_cli.builds import mismatches
from anc_cli.cli.app import (
    CliError,
    JsonOption,
    QuietOption,
    SeedOption,
    SetOption,
    WorldOption,
    app,
    report_result,
    warn,
    world_of,
    writable,
)
from anc_cli.cli.partners import replay_set
from anc_cli.cli.render import (
    render_info,
    render_pretrain,
    render_report,
    render_study,
    render_sweep_report,
    stage_progress,
)
from anc_cli.cli.screen import play_trajectory, record_live
from anc_cli.config import WorldConfig, differing, from_dict
from anc_cli.sim.baselines import BASELINES
from anc_cli.sim.bots import BOTS, SPREADS, record_bot
from anc_cli.stages.partners import trace_set
from anc_cli.stages.pretrain import pretrain_net
from anc_cli.stages.record import player_robot
from anc_cli.stages.replay import replay_baseline, replay_evolved
from anc_cli.store.evolution import read_evolution
from anc_cli.store.format import check_inputs, describe, read_artefact, read_header
from anc_cli.store.trace import read_trace, write_trace
from anc_cli.store.weights import summary_of, write_weights
from anc_cli.store.world import differences
from anc_cli.view.gif import write_gif
from anc_cli.view.keys import HeldKeys
from anc_cli.view.scene import trajectory_scenes, view_box

MAX_SECONDS = 3600.0  # a trace of an hour is 216,000 ticks; an evolution replays all of them


@app.command(epilog="Examples: anc pretrain all --seed 0 ; "
             "anc pretrain wave --out-dir /tmp/nets --json")
def pretrain(
    net: Annotated[str, typer.Argument(help="timing, wave, position, presence, or all.")],
    seed: SeedOption = 0,
    out_dir: Annotated[Path, typer.Option("--out-dir", help="Folder for <net>.h5.")]
    = Path("artefacts"),
    world: WorldOption = None,
    settings: SetOption = None,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Train the timing, wave, position and presence nets -> artefacts/<net>.h5.

    Each net's bar (SPEC §4) is measured on held-out data and stored in its artefact; the
    command exits 1 if a bar is not met (the artefact is still written, for inspection).
    """
    if net not in (*NETS, "all"):
        raise CliError(f"NET must be one of {', '.join(NETS)} or all, got '{net}'")
    writable(out_dir, "--out-dir", folder=True)
    names = NETS if net == "all" else (net,)
    cfg = world_of(world, settings)
    results, failed = {}, []
    with stage_progress(quiet) as progress:
        for name in names:
            trained = pretrain_net(name, cfg, seed, progress)
            progress.finish(name)
            path = write_weights(out_dir / f"{name}.h5", trained, cfg, seed)
            results[name] = dict(summary_of(trained), out=str(path))
            failed += [f"{name}: {bar.describe()}" for bar in trained.failed()]
    if as_json:
        typer.echo(json.dumps({"nets": results, "bars_met": not failed}, sort_keys=True))
    elif not quiet:
        render_pretrain(results)
    if failed:
        typer.echo("anc pretrain: bar not met: " + "; ".join(failed), err=True)
        raise typer.Exit(1)


@app.command(epilog="Examples: anc record --out traces/mine.h5 ; "
             "anc record --controller artefacts/evolved-low.h5 --seconds 30 --out traces/mine.h5 ; "
             "anc record --bot low --seed 1 --out traces/low.h5 ; "
             "anc record --bot high --habits busy --seed 201 --out traces/high/train/bot-201.h5")
def record(
    out: Annotated[Path, typer.Option("--out", help="Trace artefact to write.")],
    bot: Annotated[str | None, typer.Option("--bot", help="Scripted human: low or high.")] = None,
    habits: Annotated[str, typer.Option(
        "--habits", help="With --bot: narrow (the shipped traces' spread of squeezes, waits "
        "and release heights), wide (a person's, and pauses in the bulges) or busy (wide, "
        "with a busy person's bulges: the key held 1.5-3 s, let go at most 0.2 s).")]
    = "narrow",
    controller: Annotated[Path | None, typer.Option(
        "--controller", help="Play beside this evolved robot (an evolution artefact).")] = None,
    baseline: Annotated[str | None, typer.Option(
        "--baseline", help="Play beside a reference robot: straight (default) or wave.")] = None,
    seconds: Annotated[float, typer.Option("--seconds", min=1.0, max=MAX_SECONDS,
                                           help="Trace length, s.")] = 40.0,
    tap_hold: Annotated[float, typer.Option(
        "--tap-hold", min=0.05, max=2.0, help="How long one press of a key holds it, s "
        "(longer than your terminal's autorepeat delay; shorter gives finer wall moves).")]
    = HeldKeys.first_gap,
    repeat_hold: Annotated[float, typer.Option(
        "--repeat-hold", min=0.02, max=1.0, help="How long a key stays held after its last "
        "autorepeat, s.")]
    = HeldKeys.repeat_gap,
    seed: SeedOption = 0,
    world: WorldOption = None,
    settings: SetOption = None,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Record a human (or scripted bot) trace -> traces/<name>.h5 (in the --world given: the
    trace carries it, and every later stage plays it there).

    Without --bot you play in the terminal, in real time: left/right (or a/d) move your wall
    toward or away from the robot, up/down (w/s) roll its bulge, space releases the ball, p
    pauses, q ends and saves (so does the end of the time). The robot runs its controller
    beside you; replaying the trace with the same controller gives the same game.
    """
    writable(out, "--out")
    if bot is not None:
        if controller is not None or baseline is not None:
            raise CliError("--bot plays beside the straight robot: drop --controller/--baseline")
        if bot not in BOTS:
            raise CliError(f"--bot must be one of {', '.join(BOTS)}, got '{bot}'")
        if habits not in SPREADS:
            raise CliError(f"--habits must be one of {', '.join(SPREADS)}, got '{habits}'")
        trace, result = record_bot(bot, world_of(world, settings), seed, seconds,
                                   spread=habits)
        write_trace(out, trace, seed)
        summary = {"out": str(out), "producer": trace.producer, "ticks": trace.ticks,
                   "release_tick": trace.release_tick, "bot_game": result.summary()}
        report_result(summary, as_json, quiet)
        return
    if controller is not None and baseline is not None:
        raise CliError("give --controller or --baseline, not both")
    if baseline is not None and baseline not in BASELINES:
        raise CliError(f"--baseline must be one of {', '.join(BASELINES)}, got '{baseline}'")
    if not sys.stdin.isatty():
        raise CliError("interactive recording needs a terminal on stdin (or use --bot low|high)")
    asked = world_of(world, settings)
    robot, cfg, name = player_robot(controller, baseline or "straight", asked)
    if cfg != asked and (world is not None or settings):
        raise CliError(f"{controller} was evolved in another world than --world/--set "
                       f"(it plays in its own)")
    game, ended_by = record_live(robot, cfg, seconds, HeldKeys(tap_hold, repeat_hold))
    if not game.actions:
        raise CliError("nothing was played: no trace written")
    trace = game.trace()
    write_trace(out, trace, seed)
    end = game.result()
    report_result({"out": str(out), "producer": trace.producer, "controller": name,
             "ticks": trace.ticks, "release_tick": trace.release_tick, "ended_by": ended_by,
             "game": {"outcome": end.outcome, "tick": end.tick, "ball_m": list(end.ball)}},
            as_json, quiet)


@app.command(epilog="Examples: anc replay artefacts/evolved-low.h5 --draws 12 --out "
             "artefacts/replay-low.h5 ; anc replay --trace traces/low.h5 --baseline wave --json ; "
             "anc replay artefacts/evolved-low.h5 --trace traces/low/held-out --draws 4 (each "
             "trace's outcome and the win rate)")
def replay(
    artefact: Annotated[Path | None, typer.Argument(help="An evolution artefact to replay.")]
    = None,
    trace_paths: Annotated[list[Path] | None, typer.Option(
        "--trace", help="Trace to replay (default: the one the artefact was evolved on). "
        "Give it again, or a folder, for a set: each trace's outcome and the win rate (--out "
        "then writes a partners artefact).")]
    = None,
    baseline: Annotated[str | None, typer.Option(
        "--baseline", help="Reference controller instead of an artefact: straight or wave.")]
    = None,
    weights_dir: Annotated[Path | None, typer.Option(
        "--weights-dir", help="Folder of the nets (default: where evolve read them).")] = None,
    accepted: Annotated[int | None, typer.Option(
        "--accepted", min=0, help="Replay the k-th accepted chromosome (0: the initial one).")]
    = None,
    out: Annotated[Path | None, typer.Option("--out", help="Trajectory artefact to write.")]
    = None,
    no_ball: Annotated[bool, typer.Option(
        "--no-ball", help="No ball in reach: the robot on its own activity (default mode).")]
    = False,
    view: Annotated[bool, typer.Option(
        "--view", help="Show the replay live in the terminal (Braille picture).")] = False,
    speed: Annotated[float, typer.Option(
        "--speed", min=0.01, help="With --view: playback speed (1 = real time).")] = 1.0,
    gif: Annotated[Path | None, typer.Option("--gif", help="Write an animated GIF here.")]
    = None,
    gif_fps: Annotated[int, typer.Option("--gif-fps", min=1, max=60,
                                         help="Frames per second of the GIF.")] = 20,
    world: Annotated[Path | None, typer.Option(
        "--world", help="Insist on this world (a TOML file, as record's): a trace recorded "
        "in another is refused (a trace plays only in its own world).")] = None,
    settings: SetOption = None,
    draws: Annotated[int, typer.Option(
        "--draws", min=0, help="Also play the evolved robot on this many fresh noise draws "
        "(summary: fresh_wins, fresh_mean_rise_m, fresh_mean_wave_activity): learnt, or one "
        "lucky draw?")] = 0,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Re-simulate a trace with an evolved robot or a baseline -> a trajectory artefact.

    --view plays it in the terminal, --gif writes an animation (no display needed). Against a
    set of traces (--trace twice or more, or a folder) it plays every one and says which it
    won, and the win rate (also on --draws fresh noise draws).
    """
    if draws and (artefact is None or no_ball):
        raise CliError("--draws needs an evolution artefact and the ball")
    writable(out, "--out")
    writable(gif, "--gif")
    if artefact is not None and baseline is not None:
        raise CliError("give an evolution artefact or --baseline, not both")
    name = None if artefact is not None else baseline or "straight"
    if name is not None and name not in BASELINES:
        raise CliError(f"--baseline must be one of {', '.join(BASELINES)}, got '{name}'")
    traces = trace_set(trace_paths) if trace_paths else ()
    if len(traces) > 1 or (trace_paths and any(p.is_dir() for p in trace_paths)):
        if gif or view or no_ball:
            raise CliError("against a set of traces: no --gif, --view or --no-ball (replay "
                           "one trace for those)")
        if accepted is not None and artefact is None:
            raise CliError("--accepted is for an evolution artefact, not a baseline")
        replay_set(traces, artefact, name, weights_dir, draws, out, as_json, quiet, accepted)
        return
    trace_path = traces[0] if traces else None
    if view and not sys.stderr.isatty():
        raise CliError("--view needs a terminal on stderr")
    if name is not None and trace_path is None:
        raise CliError("--trace is needed to replay a baseline")
    if world is not None or settings:
        _insist_on_world(world_of(world, settings), trace_path, artefact)
    if name is not None:
        played = replay_baseline(trace_path, name, with_ball=not no_ball)
    else:
        differ = mismatches(read_header(artefact).get("builds", {}))
        warn([f"{artefact} was evolved on other builds ({', '.join(differ)}): its replay may "
              f"not give the stored fitness"] if differ else [])
        with stage_progress(quiet or not draws) as progress:
            played = replay_evolved(artefact, trace_path, weights_dir, accepted,
                                    with_ball=not no_ball, draws=draws,
                                    on_draw=lambda k: progress("fresh noise", k, draws))
    if out is not None:
        played.write(out)
    arrays, world_cfg = played.recorder.arrays(), played.trace.world
    if gif is not None:
        every = max(1, round(1.0 / (gif_fps * world_cfg.control_dt)))
        write_gif(gif, trajectory_scenes(arrays, world_cfg, every), view_box(world_cfg),
                  every * world_cfg.control_dt)
    if view:
        play_trajectory(arrays, world_cfg, played.result.outcome, speed)
    report_result(played.summary, as_json, quiet)


def _insist_on_world(expected: WorldConfig, trace_path: Path | None,
                     artefact: Path | None) -> None:
    """CliError unless the trace to replay (or the run's own) was recorded in ``expected``:
    checked before the game is played."""
    recorded = (read_trace(trace_path) if trace_path is not None
                else read_evolution(artefact)).world
    if recorded != expected:
        differ = differing(recorded, expected)
        raise CliError(f"the trace was recorded in another world than --world/--set "
                       f"(it differs in {', '.join(differ)})")


@app.command(epilog="Examples: anc report ; anc report artefacts/paper --out /tmp/paper-report "
             "--json")
def report(
    folder: Annotated[Path, typer.Argument(help="Folder of artefacts (nets, runs, replays).")]
    = Path("artefacts"),
    out: Annotated[Path | None, typer.Option(
        "--out", help="Folder for report.md, index.html and the PNGs (default: FOLDER/report).")]
    = None,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Turn a folder of artefacts into report.md, index.html and figures; a sweep's folder
    (anc sweep) into the statistics over its seeds.

    Figures: fitness against accepted mutations, ball height over time (evolved robots and
    baselines), a kymograph of the muscle commands, 5-flop state occupancy, the intrinsic share
    of activity, pretraining curves and bars; a table sets the experiments against the paper's
    findings. On a sweep: each group's median, IQR and bootstrap 95 % CI per measure, and
    each finding's test across seeds (Mann-Whitney U and A12, or a binomial test), with strip
    plots; --json gives them under sweep.groups and sweep.verdicts. On a study's folder
    (anc serve --study): its games and outcomes by condition and by participant.
    """
    from anc_cli.report.document import build_report  # matplotlib: 0.5 s, only when needed
    from anc_cli.report.study_document import build_study_report, is_study
    from anc_cli.report.sweep import is_sweep
    from anc_cli.report.sweep_document import build_sweep_report

    out = out if out is not None else folder / "report"
    writable(out, "--out", folder=True)
    if folder.is_dir() and is_study(folder):  # a study's record (anc serve --study)
        made = build_study_report(folder, out)
        if as_json:
            typer.echo(json.dumps(made.summary(), sort_keys=True))
        elif not quiet:
            render_study(made.record)
        return
    sweep = folder.is_dir() and is_sweep(folder)
    made = build_sweep_report(folder, out) if sweep else build_report(folder, out)
    if as_json:
        typer.echo(json.dumps(made.summary(), sort_keys=True))
    elif not quiet:
        (render_sweep_report if sweep else render_report)(made.summary())


@app.command(epilog="Examples: anc info artefacts/timing.h5 ; anc info traces/low.h5 --json")
def info(
    file: Annotated[Path, typer.Argument(help="An anc artefact (.h5).")],
    as_json: JsonOption = False,
) -> None:
    """Say what an artefact is: kind, schema, provenance, config, datasets, headline figures,
    and how its world differs from the shipped one."""
    artefact = read_artefact(file)
    description = describe(artefact)
    description["inputs"] = [dict(ref.to_dict(), status=status)
                             for ref, status in check_inputs(artefact)]
    description["build_mismatches"] = mismatches(artefact.builds)
    world = artefact.config.get("world", artefact.config if artefact.kind == "trace" else None)
    if isinstance(world, dict):
        description["world_differences"] = differences(from_dict(WorldConfig, world))
    if as_json:
        typer.echo(json.dumps(description, indent=2, sort_keys=True))
    else:
        render_info(description)
    warn([f"{file} was written on other builds ({', '.join(description['build_mismatches'])}): "
          f"replayed here it may give other bits"] if description["build_mismatches"] else [])
