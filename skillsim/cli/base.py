"""The command group and the options its commands share (lengths in mm at this edge)."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from pathlib import Path

import click

from skillsim import terminal
from skillsim.config import ConfigError
from skillsim.jobs import RAY_EXTRA, Backend, started
from skillsim.policy import GuidanceConfig
from skillsim.scenario import check_duration
from skillsim.skillnet.threads import set_threads
from skillsim.trainee import PROFILES


@contextlib.contextmanager
def flags(*fields: str) -> Iterator[None]:
    """Within the block, an error about one of the config ``fields`` names the flag the user
    typed instead: ``trial_s: expected ...`` becomes ``--trial-s: expected ...`` (and
    ``mentor my.csv: ...`` ``--mentor my.csv: ...``)."""
    try:
        yield
    except ConfigError as exc:
        text = str(exc)
        head = text.split(":", 1)[0].split(" ", 1)[0]
        if head not in fields:
            raise
        raise ConfigError("--" + head.replace("_", "-") + text[len(head) :]) from None


def check_resume(resume: bool, out: Path | None) -> None:
    """``--resume`` needs ``--out`` (checked before any work starts)."""
    if resume and out is None:
        raise ConfigError("--resume: needs --out, the folder that holds the sweep's journal")


def option(*names: str, **kwargs):
    """``click.option`` that shows its default in the help when it has one."""
    return click.option(*names, show_default="default" in kwargs, **kwargs)


def _check_duration(
    ctx: click.Context, param: click.Parameter, value: float | None
) -> float | None:
    return value if value is None else check_duration(value, "--duration")


def comma_list(ctx: click.Context, param: click.Parameter, value: str) -> tuple[str, ...]:
    """A comma-separated list as a tuple of its non-empty names."""
    return tuple(name.strip() for name in value.split(",") if name.strip())


#: options shared by several commands
PATH = click.Path(path_type=Path)
seed_option = option("--seed", type=click.IntRange(min=0), default=0)
weights_option = option("--weights", type=PATH, help="A SkillNet checkpoint.")
resume_option = option(
    "--resume",
    is_flag=True,
    help="Go on with the unfinished sweep whose journal is in --out (the same command).",
)
scenario_option = option("--scenario", default="squiggly", help="Built-in name or .toml path.")
mentor_option = option(
    "--mentor",
    default=GuidanceConfig.mentor,
    help="A library mentor (TASK-expert or TASK-right, TASK a built-in scenario) or a "
    ".csv/.npy file of positions (m, 30 Hz) whose first 20 s are the window.",
)


def hand_option(default: str, why: str):
    """``--hand``, one of the named profiles; ``why`` says why the command's default is
    ``default``."""
    return option(
        "--hand",
        type=click.Choice(sorted(PROFILES)),
        default=default,
        help=f"The trainee's hand profile: right (dominant), left (non-dominant), expert or "
        f"novice. Default {default}: {why}.",
    )


def duration_option(help: str):
    """``--duration`` in simulated seconds, checked by the scenario's rule."""
    return option("--duration", type=float, callback=_check_duration, help=help)


def json_option(what: str):
    """``--json PATH`` (``-``: standard output); ``what`` starts its help."""
    dash = click.Path(path_type=Path, allow_dash=True)
    return option("--json", "json_path", type=dash, help=f"{what} ('-': standard output).")


def say_written(paths: list[Path]) -> None:
    """Name the files written, folder by folder, on stderr."""
    for folder in dict.fromkeys(p.parent for p in paths):
        names = ", ".join(p.name for p in paths if p.parent == folder)
        terminal.stderr.print(f"written: {names} in {folder}")


def backend_options(command: Callable) -> Callable:
    """``--workers``, ``--backend`` and ``--ray-address``, given to ``command`` as one
    ``backend`` (:class:`skillsim.jobs.Backend`)."""

    @functools.wraps(command)
    def with_backend(*args, workers: int, backend: str, ray_address: str | None, **kwargs):
        where = Backend(kind=backend, workers=workers, address=ray_address)
        with started(where):  # one Ray for the whole command, shut down however it ends
            return command(*args, backend=where, **kwargs)

    options = [
        option(
            "--workers",
            type=click.IntRange(1, 64),
            default=2,
            help="Worker processes (local), or CPUs of the local Ray started for the run.",
        ),
        option(
            "--backend",
            type=click.Choice(["local", "ray"]),
            default="local",
            help=f"Where the jobs run: local processes, or Ray ({RAY_EXTRA}).",
        ),
        option(
            "--ray-address",
            help="The Ray cluster to run on (default: $RAY_ADDRESS, else a local Ray).",
        ),
    ]
    for add in reversed(options):
        with_backend = add(with_backend)
    return with_backend


def threads_option(command: Callable) -> Callable:
    """``--threads N``: the threads of SkillNet's passes (``skillsim.skillnet.threads``)."""

    @functools.wraps(command)
    def with_threads(*args, threads: int | None, **kwargs):
        set_threads(threads)
        return command(*args, **kwargs)

    return option(
        "--threads",
        type=click.IntRange(min=1),
        help="Threads of SkillNet's passes [default: $OMP_NUM_THREADS if set, else 1].",
    )(with_threads)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="skillsim")
def cli() -> None:
    """Simulated mentor-trainee haptic training on a Phantom Premium (MuJoCo)."""
