"""``anc evolve``: its options, and the request they make (``anc sweep`` parses its evolve
options with this command's own parser, so both take the same options alike)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

import typer

from anc_cli.cli.app import (
    CliError,
    JsonOption,
    QuietOption,
    SeedOption,
    TlsCaOption,
    TlsCertOption,
    TlsKeyOption,
    app,
    cores_warning,
    in_panels,
    report_result,
    warn,
    writable,
)
from anc_cli.cli.render import evolve_progress, render_verdict
from anc_cli.config import ControllerConfig
from anc_cli.evolve.climber import GROWTH_CAP
from anc_cli.evolve.config import EvolveConfig
from anc_cli.evolve.driver import TlsFiles
from anc_cli.evolve.presets import PRESETS, preset_help, with_preset
from anc_cli.evolve.stop import StopRule
from anc_cli.stages.evolve import EvolveRequest, evolve_experiment
from anc_cli.stages.partners import trace_set


@app.command(epilog="Examples: anc evolve --trace traces/low.h5 --evaluations 800 "
             "--win-height exit --effort-cost 0.02 --initiator-gene --out "
             "artefacts/evolved-low.h5 (make all's run) ; anc evolve --trace traces/high.h5 "
             "--accepted 5000 --workers 2 --resume --out artefacts/evolved-high.h5 (SPEC's 192 "
             "genes, the paper's rule) ; anc evolve --trace traces/low/train --evaluations 400 "
             "--out artefacts/evolved-low-partners.h5 (every trace of a folder, each mutant "
             "plays them all) ; anc evolve --trace traces/low.h5 --strategy cma --evaluations "
             "800 --out artefacts/cma-low.h5 (CMA-ES)")
def evolve(
    ctx: typer.Context,
    trace: Annotated[list[Path], typer.Option(
        "--trace", help="Human trace to evolve against; give it again, or a folder of "
        "traces, and each mutant plays every one (its partners).")],
    out: Annotated[Path, typer.Option("--out", help="Evolution artefact to write (and resume).")],
    weights_dir: Annotated[Path, typer.Option("--weights-dir",
                                              help="Folder of the four pretrained nets.")]
    = Path("artefacts"),
    accepted: Annotated[int | None, typer.Option("--accepted", min=1,
                                                 help="Stop after this many accepted mutations.")]
    = None,
    evaluations: Annotated[int | None, typer.Option("--evaluations", min=1,
                                                    help="Stop after this many mutants.")] = None,
    minutes: Annotated[float | None, typer.Option("--minutes", min=0.0,
                                                  help="Stop after this many minutes.")] = None,
    target: Annotated[float | None, typer.Option(
        "--target", help="Stop at this fitness (m): the parent's (with --compare mean: the "
        "mean of at least 3 replays of it).")]
    = None,
    until_unbeatable: Annotated[bool, typer.Option(
        "--until-unbeatable", help="Also stop once the parent scores the most any chromosome "
        "can (every game won, none bent in: a robot that stands straight while its partners "
        "lift): from there mutants only tie it (with --compare mean: the mean of at least 3 "
        "replays of it, the parent kept meanwhile). Beside a budget; needs --win-height "
        "exit and no --effort-clock.")]
    = False,
    seed: SeedOption = 0,
    workers: Annotated[int, typer.Option("--workers", min=1,
                                         help="Evaluation processes (default: all cores).")]
    = os.cpu_count() or 1,
    children: Annotated[int, typer.Option("--children", min=1,
                                          help="Mutants per generation (1: the paper's (1+1)).")]
    = 1,
    compare: Annotated[str, typer.Option(
        "--compare", help="stored: mutants face the parent's score when it was accepted (the "
        "paper); mean: the parent is replayed every generation and they face its mean; "
        "paired: replayed so, they face its replay on their own noise draw.")]
    = "stored",
    resolution: Annotated[float, typer.Option(
        "--resolution", min=0.0, help="Compare heights to this, m (0: to the last bit).")]
    = 0.0,
    mutation_size: Annotated[float, typer.Option(
        "--mutation-size", help="A mutated wave gene changes by up to +- this.")]
    = EvolveConfig.mutation_size,
    w3_mutation_size: Annotated[float, typer.Option(
        "--w3-mutation-size", help="A mutated W3 gene (position -> 3-flop), or the "
        "initiator gene, changes by up to +- this.")]
    = EvolveConfig.w3_mutation_size,
    touch_mutation_size: Annotated[float, typer.Option(
        "--touch-mutation-size", help="With --touch-gene: a mutated touch threshold changes by "
        "up to +- this (in summed readings).")]
    = EvolveConfig.touch_mutation_size,
    touch_patience: Annotated[int, typer.Option(
        "--touch-patience", min=0, help="With --touch-gene: the touch threshold's step grows "
        "by --touch-mutation-size after every this many mutants without a better score (up "
        f"to {GROWTH_CAP} times), and is back to it once the score rises (0: a fixed step).")]
    = EvolveConfig.touch_patience,
    w3_patience: Annotated[int, typer.Option(
        "--w3-patience", min=0, help="The W3 genes' step grows by --w3-mutation-size after "
        f"every this many mutants without a better score (up to {GROWTH_CAP} times), and is "
        "back to it once the score rises (0: a fixed step).")]
    = EvolveConfig.w3_patience,
    restart_after: Annotated[int, typer.Option(
        "--restart-after", min=0, help="A climb that has gone this many mutants without a "
        "better score ends, and the next starts from the initial chromosome; the best climb's "
        "parent (by its score) is the run's best (0: one climb).")]
    = EvolveConfig.restart_after,
    restart_unwon: Annotated[int, typer.Option(
        "--restart-unwon", min=0, help="A climb whose parent has won none of its games after "
        "this many mutants ends, and the next starts from the initial chromosome (0: never).")]
    = EvolveConfig.restart_unwon,
    climb_length: Annotated[int, typer.Option(
        "--climb-length", min=0, help="A climb ends after this many mutants and the next "
        "starts from the initial chromosome: --evaluations 400 --climb-length 200 is the best "
        "of two climbs (0: one climb).")]
    = EvolveConfig.climb_length,
    win_height: Annotated[str, typer.Option(
        "--win-height", help="A won game's h_f: ball (its centre at the win tick, SPEC) or "
        "exit (the gap's exit, the straight robot's top plus the radius: every win alike).")]
    = EvolveConfig.win_height,
    effort_cost: Annotated[float, typer.Option(
        "--effort-cost", help="A won game gains this, m, per bend-second it did not spend "
        "(mean |u - 0.5| x s, of 0.5 over the trace): wins that bend less or sooner rank "
        "higher (0: the paper's fitness).")]
    = EvolveConfig.effort_cost,
    effort_resolution: Annotated[float, typer.Option(
        "--effort-resolution", min=0.0, help="A win's effort gain (--effort-cost times the "
        "bend-seconds saved) is compared to this, m (0: as it is).")]
    = EvolveConfig.effort_resolution,
    effort_basis: Annotated[str, typer.Option(
        "--effort-basis", help="What a win's bend-seconds saved count: spent (the most the "
        "trace allows less those spent: a quicker win saves the time it did not take) or rate "
        "(the most less the mean |u - 0.5| over all the trace's time after the release: only "
        "bending less each second saves).")]
    = EvolveConfig.effort_basis,
    effort_clock: Annotated[float, typer.Option(
        "--effort-clock", min=0.0, help="A won game also spends this many bend-seconds each "
        "second from the release to its end (a price on its time, beside either basis; 0: "
        "none).")]
    = EvolveConfig.effort_clock,
    pool_score: Annotated[str, typer.Option(
        "--pool-score", help="Against several traces, a mutant's score: the mean of its "
        "games' scores, the worst (min) or the lower quartile (q25).")]
    = EvolveConfig.pool_score,
    initiator_gene: Annotated[bool, typer.Option(
        "--initiator-gene", help="Also evolve the 5-flop's ball weight (presence -> state 3, "
        "the wave's initiator) from its fixed value: 193 genes, an extension of SPEC's 192.")]
    = False,
    ball_weight: Annotated[float, typer.Option(
        "--ball-weight", min=0.0, help="The 5-flop's ball weight: presence p into its wave "
        "neuron (state 3), or, with --initiator-gene, that gene's starting value. 0 leaves "
        "the wave's start to the touch gene and the default mode's own cycles.")]
    = ControllerConfig.ball_weight,
    touch_gene: Annotated[bool, typer.Option(
        "--touch-gene", help="Also evolve a threshold on the summed touch readings that drives "
        "the wave's initiator (a ball pressed into the body reads more than a pinned one): the "
        "wave can wait for the release. An extension: one more gene.")]
    = False,
    latch_weight: Annotated[float, typer.Option(
        "--latch-weight", help="The 5-flop's own wave state into its wave neuron, with this "
        "weight: a wave once started keeps on while the ball is there (0: SPEC's wiring).")]
    = 0.0,
    strategy: Annotated[str, typer.Option(
        "--strategy", help="hill: the paper's mutation-selection climber; cma: CMA-ES "
        "(pycma), through the same evaluators, artefact and replay.")]
    = EvolveConfig.strategy,
    population: Annotated[int, typer.Option(
        "--population", min=0, help="With --strategy cma: samples a generation (0: pycma's "
        "default, 4 + 3 ln(genes), 19 for 193 genes).")]
    = EvolveConfig.population,
    sigma0: Annotated[float, typer.Option(
        "--sigma0", help="With --strategy cma: the initial step size, in the genes' units.")]
    = EvolveConfig.sigma0,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Play the games on this Dask cluster: a scheduler's address "
        "(tcp://host:8786) or its scheduler file. Default: --workers local processes.")]
    = None,
    tls_ca_file: TlsCaOption = None,
    tls_cert: TlsCertOption = None,
    tls_key: TlsKeyOption = None,
    resume: Annotated[bool, typer.Option("--resume",
                                         help="Continue the run stored in --out.")] = False,
    start: Annotated[Path | None, typer.Option(
        "--start", help="Start from this evolution run's best chromosome (a warm start, "
        "recorded as an input; restarts go back to it), not from --seed's initial one. It "
        "must have been evolved with the same controller options.")] = None,
    checkpoint_seconds: Annotated[float, typer.Option("--checkpoint-seconds", min=0.0,
                                                      help="Checkpoint interval, s.")] = 5.0,
    preset: Annotated[str | None, typer.Option(
        "--preset", help=f"A named set of these options ({', '.join(PRESETS)}: the runs make "
        "all and make paper make, listed above); an option given beside it overrides it.")]
    = None,
    as_json: JsonOption = False,
    quiet: QuietOption = False,
) -> None:
    """Evolve the controller's 192 genes (193 with --initiator-gene) against a trace ->
    artefacts/evolved-<name>.h5.

    A mutation-selection hill climber: each mutant replays the whole trace; it replaces the
    parent if its score (the ball's rise, m; a win's, with --win-height exit, the gap's exit,
    plus --effort-cost per bend-second it saved) is at least the parent's. Against several
    traces each mutant plays every one, and (with --win-height exit) stops once no game left
    can bring it to the parent's score: the same run, fewer games. Results depend only on
    --seed, never on --workers or --scheduler. Without --resume an existing --out is replaced.
    """
    writable(out, "--out")
    request = request_of(preset_params(ctx))
    if request.scheduler is None:
        warn(cores_warning(request.workers))
    with evolve_progress(quiet, evaluations) as progress:
        summary = evolve_experiment(request, progress)
    warn(summary.get("warnings", []))
    report_result(dict(summary, out=str(out)), as_json, quiet)
    if not as_json and (not quiet or summary.get("below_bar")):
        render_verdict(out, summary)  # the last line: what its robot wins of its partners


evolve.__doc__ += f"""
    Presets (--preset NAME): {preset_help()}.
    """

PANELS = {  # anc evolve --help, in panels
    "Inputs and output": ("--trace", "--out", "--weights-dir", "--start", "--resume",
                          "--checkpoint-seconds", "--preset"),
    "Budget": ("--accepted", "--evaluations", "--minutes", "--target", "--until-unbeatable"),
    "Search": ("--children", "--compare", "--resolution", "--mutation-size",
               "--w3-mutation-size", "--touch-mutation-size", "--touch-patience", "--w3-patience",
               "--restart-after", "--restart-unwon", "--climb-length", "--strategy",
               "--population", "--sigma0"),
    "Scoring": ("--win-height", "--effort-cost", "--effort-resolution", "--effort-basis",
                "--effort-clock", "--pool-score"),
    "Controller extensions": ("--initiator-gene", "--ball-weight", "--touch-gene",
                              "--latch-weight"),
    "Compute": ("--workers", "--scheduler", "--tls-ca-file", "--tls-cert", "--tls-key"),
}
in_panels("evolve", PANELS)


def preset_params(ctx: typer.Context, command: str = "anc evolve") -> dict[str, Any]:
    """The parsed options with ``--preset``'s values for those not typed on the command line
    (CliError, one line, for an unknown preset)."""
    typed = {name for name in ctx.params
             if getattr(ctx.get_parameter_source(name), "name", "") in ("COMMANDLINE",
                                                                         "ENVIRONMENT")}
    try:
        return with_preset(ctx.params, typed, ctx.params.get("preset"))
    except ValueError as err:
        raise CliError(f"{command}: {err}") from None


def request_of(params: dict[str, Any], command: str = "anc evolve") -> EvolveRequest:
    """The request ``anc evolve``'s parsed options ``params`` make (CliError, naming
    ``command``, for a missing budget or an impossible setting)."""
    p = params
    stop = StopRule(accepted=p["accepted"], evaluations=p["evaluations"],
                    minutes=p["minutes"], target=p["target"],
                    until_unbeatable=p["until_unbeatable"])
    if not stop.is_set():
        raise CliError(f"{command}: give a budget: --accepted, --evaluations, --minutes or "
                       f"--target")
    if stop.until_unbeatable and p["win_height"] != "exit":
        raise CliError(f"{command}: --until-unbeatable needs --win-height exit (only then has "
                       f"a score a most that a game reaches)")
    if stop.until_unbeatable and p["effort_clock"]:
        raise CliError(f"{command}: --until-unbeatable cannot be given with --effort-clock (a "
                       f"win's time is priced and no least time is known that a game reaches, "
                       f"so a score has no most)")
    return EvolveRequest(
        traces=trace_set(p["trace"]), weights_dir=p["weights_dir"], out=p["out"],
        seed=p["seed"], workers=p["workers"], scheduler=p["scheduler"],
        tls=TlsFiles(p["tls_ca_file"], p["tls_cert"], p["tls_key"]),
        evolve=_evolve_config(command, **{name: p[name] for name in EVOLVE_OPTIONS}),
        controller=ControllerConfig(ball_weight=p["ball_weight"],
                                    initiator_gene=p["initiator_gene"],
                                    touch_gene=p["touch_gene"],
                                    latch_weight=p["latch_weight"]),
        stop=stop, resume=p["resume"], checkpoint_every_s=p["checkpoint_seconds"],
        preset=p.get("preset"), start=p.get("start"))


# the EvolveConfig fields the options set
EVOLVE_OPTIONS = ("children", "compare", "resolution", "mutation_size", "w3_mutation_size",
                  "touch_mutation_size", "touch_patience", "w3_patience", "restart_after",
                  "restart_unwon", "climb_length", "win_height", "effort_cost",
                  "effort_resolution", "effort_basis", "effort_clock", "pool_score",
                  "strategy", "population", "sigma0")


def _evolve_config(command: str, **settings: Any) -> EvolveConfig:
    try:
        return EvolveConfig(**settings)
    except ValueError as err:
        raise CliError(f"{command}: {err}") from None

