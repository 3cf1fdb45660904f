"""The commands about one trial: `skillsim run`, `assess` and `transfer`."""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import click

from skillsim import interrupts, terminal, trial
from skillsim import scenario as scenario_mod
from skillsim.cli.base import (
    PATH,
    cli,
    duration_option,
    flags,
    hand_option,
    json_option,
    mentor_option,
    option,
    scenario_option,
    seed_option,
    threads_option,
    weights_option,
)
from skillsim.config import SkillsimError, to_dict
from skillsim.guidance import check_inputs, guidance_overrides
from skillsim.outputs import check_outputs, write_json
from skillsim.pace import self_paced
from skillsim.policy import GUIDANCE, GuidanceConfig
from skillsim.scenario import MAX_DURATION_S
from skillsim.session import Session, SessionConfig, config_dict, trial_config
from skillsim.skillnet.checkpoint import load_checkpoint
from skillsim.skillnet.model import SkillNetConfig
from skillsim.trainee import PROFILES, hand_overrides
from skillsim.transfer import PaperTransferConfig, SkillTransferConfig


@cli.command()
@scenario_option
@hand_option("right", "the trainee's own, dominant hand")
@option(
    "--guidance",
    default="skill",
    help=f"One of {', '.join(GUIDANCE)}; or module:attr (a GuidancePolicy subclass or a "
    "function observation -> force in N); or a Stable-Baselines3 .zip trained on "
    "skillsim/Guidance-v0 (extra 'rl').",
)
@mentor_option
@option("--stiffness", type=float, help="K of the paper and fixture springs, N/m (all axes) [100].")
@option("--damping", type=float, help="B of the skill, damping and canceller policies, N s/m [40].")
@weights_option
@duration_option(f"Simulated seconds, 1 to {MAX_DURATION_S:g} [default: the scenario's].")
@option(
    "--pace",
    type=click.Choice(["paced", "self"]),
    help="paced: the target moves on the scenario's clock; self: the trainee chooses its "
    "speed by its speed-accuracy trade-off and the task time is measured "
    "[default: the scenario's].",
)
@seed_option
@option("--record", type=PATH, help="Write a Rerun recording (.rrd).")
@json_option("Write the figures as JSON")
@option("--spawn", is_flag=True, help="Open the Rerun viewer on the recording.")
@option("--tremor-amp", type=float, help="Tremor RMS at the tip, mm.")
@option("--tremor-hz", type=float, help="Tremor centre frequency, Hz.")
@option("--noise", type=float, help="High-frequency jitter RMS at the tip, mm.")
@option("--delay", type=float, help="Visuomotor delay, s.")
@option(
    "--hand-param",
    "hand_params",
    multiple=True,
    metavar="KEY=VALUE",
    help="Set any hand parameter in SI units (a field of skillsim.trainee.HandProfile); "
    "repeatable.",
)
@threads_option
def run(
    scenario: str,
    hand: str,
    guidance: str,
    mentor: str,
    stiffness: float | None,
    damping: float | None,
    weights: Path | None,
    duration: float | None,
    pace: str | None,
    seed: int,
    record: Path | None,
    json_path: Path | None,
    spawn: bool,
    hand_params: tuple[str, ...],
    **hand_flags: float | None,
) -> None:
    """Simulate one trial and print its figures. --record also saves the resolved config as
    NAME.config.json beside the recording. A diverged or interrupted run (Ctrl-C, SIGTERM)
    writes what was asked for of the samples before it, marked "diverged" or "interrupted"."""
    task = scenario_mod.load(scenario)
    if pace is not None:
        task = task.with_pace(pace)
    if task.self_paced and duration is not None:
        raise SkillsimError(
            "--duration: a self-paced trial lasts as long as the trainee takes; leave "
            "--duration out, or give --pace paced"
        )
    profile = hand_overrides(task.hand(PROFILES[hand]), hand_flags, hand_params)
    guides = guidance_overrides(mentor, stiffness, damping, weights)
    with flags("mentor", "weights"):
        check_inputs(guides)
    config = SessionConfig(task, hand, profile, guidance=guidance, guidance_config=guides)
    config = dataclasses.replace(config, seed=seed, duration_s=duration)
    if task.self_paced:
        config, _ = self_paced(config)  # two short pilot runs find the trainee's pace
    session = Session(config)  # builds the policy: its weights, mentor, user code
    if spawn and record is None:
        record = Path(tempfile.mkdtemp(prefix="skillsim-")) / "run.rrd"
    trial.check_outputs(record, json_path)
    with terminal.progress("simulating", "samples", config.n_samples) as update:
        outcome = trial.run(session, progress=lambda done, _: update(done))
    trial.finish(outcome, record, json_path)
    terminal.console_for(json_path).print(terminal.run_table(outcome.figures))
    if record is not None:
        terminal.stderr.print(f"recording: {record}")
    if spawn:
        terminal.spawn_viewer(record)


@cli.command()
@click.argument("file", required=False, type=PATH)
@option("--scenario", help="Simulate this scenario [default: squiggly].")
@hand_option("right", "the trainee's own, dominant hand")
@seed_option
@duration_option("Simulated seconds [default: the scenario's].")
@weights_option
@option(
    "--stride",
    type=click.IntRange(min=1),
    default=SkillNetConfig.window,
    help="Samples between window starts (the window length: back-to-back 20 s windows).",
)
@json_option("Write the result")
@threads_option
def assess(
    file: Path | None,
    scenario: str | None,
    hand: str,
    seed: int,
    duration: float | None,
    weights: Path | None,
    stride: int,
    json_path: Path | None,
) -> None:
    """Expert probability of 20 s windows: of a simulated trial, or of FILE (.csv or .npy,
    T x 3 positions in m at 30 Hz). The overall figure is the mean over the windows."""
    from skillsim.skillnet.data import assess as assess_windows
    from skillsim.skillnet.data import check_positions, read_positions

    if file is not None and scenario is not None:
        raise SkillsimError("give either FILE or --scenario, not both")
    model, _ = load_checkpoint(weights)
    window = model.config.window
    if file is not None:
        positions, source = read_positions(file, window), str(file)
    else:
        scenario = scenario or "squiggly"
        config = trial_config(scenario, hand, seed=seed, duration_s=duration)
        source = f"simulated {scenario}, {hand} hand, seed {seed}"
    check_outputs({"--json": json_path}, allow_stdout=("--json",))
    if file is None:
        positions = check_positions(trial.positions(config), window, f"--scenario {scenario}")
    result = assess_windows(model, positions, stride)
    terminal.console_for(json_path).print(terminal.assessment_table(result, source))
    if json_path is not None:
        write_json(json_path, {**result, "source": source, "weights": str(weights or "default")})


@cli.command()
@scenario_option
@hand_option("left", "the paper's trainee of Fig. 6, whose window has tremor to remove")
@option("--method", type=click.Choice(["paper", "skill"]), default="skill")
@mentor_option
@seed_option
@option(
    "--start",
    type=click.FloatRange(min=0),
    default=20.0,
    help="Start of the trainee's 20 s window in the simulated trial, s.",
)
@weights_option
@option("--record", type=PATH, help="Write N, C, low-pass as .rrd.")
@json_option("Write the figures")
@threads_option
def transfer(
    scenario: str,
    hand: str,
    method: str,
    mentor: str,
    seed: int,
    start: float,
    weights: Path | None,
    record: Path | None,
    json_path: Path | None,
) -> None:
    """Enhance one 20 s window of a simulated trainee with a mentor's skill; print the measures
    of N, C and a zero-phase low-pass of N at the same max deviation."""
    from skillsim import mentors
    from skillsim import transfer as transfer_mod

    model, _ = load_checkpoint(weights)
    window, rate = model.config.window, model.config.rate_hz
    trainee = trial.TraineeWindow.of(scenario_mod.load(scenario), hand, seed, start, window, rate)
    method_config = PaperTransferConfig() if method == "paper" else SkillTransferConfig()
    with flags("mentor"):
        check_inputs(GuidanceConfig(mentor=mentor))
    engine = transfer_mod.make_transfer(model, mentors.load(mentor, window), method_config)
    trial.check_outputs(record, json_path)
    with terminal.progress("simulating the trainee", "samples", trainee.config.n_samples) as update:
        before = trainee.simulate(lambda done, _: update(done))
    figures = transfer_mod.evaluate(engine, before)
    windows = {"N": before, "C": figures.pop("enhanced"), "lowpass": figures.pop("lowpassed")}
    title = f"skill transfer · {method} · {scenario} · {hand} hand · mentor {mentor}"
    terminal.print_transfer(figures, title, terminal.console_for(json_path))
    resolved = {
        "session": config_dict(trainee.config),
        "method": method,
        "transfer": to_dict(method_config),
        "mentor": mentor,
        "window_start_s": start,
        "weights": str(weights or "default"),
    }
    result = {**figures, "method": method, "mentor": mentor}
    with interrupts.held():
        trial.write_windows(windows, rate, record, json_path, result, resolved)
