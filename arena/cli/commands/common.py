"""What every subcommand shares: the consoles and the standard streams, one-line errors with exit code 2,
and safe output files."""

from __future__ import annotations

import errno
import functools
import inspect
import io
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn, TextIO

import typer
from rich.console import Console
from rich.markup import escape

from arena.core.bounds import BOUNDS, count_problem, timeout_problem
from arena.core.errors import UserError, overflowed, shortened
from arena.core.files import check_replaceable, folder_problem, json_document, write_json
from arena.core.signals import Interrupted
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from tournaments.play.openings import PAPER

if TYPE_CHECKING:
    from tournaments.play.rules import GameRules


class _Console(Console):
    """A console whose closed output (its reader gone) raises :class:`BrokenPipeError`, for
    :func:`one_line_errors` to end the command as a Unix tool ends (Rich's own exits with code 1)."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError(errno.EPIPE, "the reader of this console's output went away")


console = _Console()
error_console = _Console(stderr=True)
USAGE_EXIT_CODE = 2
FAILED_EXIT_CODE = 1  # the command ran, but some of its work (a match, a run) failed; the failures are named
BROKEN_PIPE_EXIT_CODE = 128 + signal.SIGPIPE  # what a shell says of a Unix tool whose reader went away (141)
DEFAULT_RESULTS = Path("arena-results.sqlite")  # the results file of `arena tournament` and `arena results`
STDOUT = Path("-")  # an output option given as `-` writes to standard output (see reserve_stdout)
NARROWEST = 40  # the width the consoles take where the terminal says less (COLUMNS=0): every line still shows
_reserved: TextIO | None = None  # standard output kept for an output given as `-` (reserve_stdout), if one is


def start_command() -> None:
    """Before each command: status lines to stdout, the consoles at least :data:`NARROWEST` wide, and standard
    output replacing what its encoding cannot write (a Latin-1 stdout) instead of raising, as standard error
    already does (Python escapes it there)."""
    global _reserved
    console.stderr, _reserved = False, None
    for shown in (console, error_console):
        if shown.size.width < NARROWEST:
            shown.width = NARROWEST
    if isinstance(sys.stdout, io.TextIOWrapper):
        sys.stdout.reconfigure(errors="replace")


def printable(text: str) -> str:
    """``text`` with its control characters (a terminal's escapes, raw bytes read from a damaged file) written
    as escapes (``\\x1b``), so that a line printed never acts on the terminal."""
    return "".join(char if char.isprintable() else char.encode("unicode_escape").decode("ascii") for char in text)


def fail(message: str) -> NoReturn:
    """Print ``error: message`` on one line to stderr and exit with code 2. The message is plain text:
    a spec or path in it (``ql@runs/[red]/q.npz``) is never read as Rich markup, and a control character in it
    is escaped (:func:`printable`)."""
    line = "; ".join(printable(part.strip()) for part in message.strip().splitlines() if part.strip())
    error_console.print(f"[bold red]error:[/] {escape(line)}", highlight=False, soft_wrap=True)
    raise typer.Exit(USAGE_EXIT_CODE)


@dataclass
class Tally:
    """How much of a command's work (``what``: ``"matches"``, ``"runs"``) is stored so far, of ``total``;
    ``recount`` (where given) reads it from the results file, which a signal can reach between a unit's
    commit and the callback that counts it."""

    what: str
    stored: int = 0
    total: int | None = None
    recount: Callable[[], int] | None = None

    def started(self, stored: int, total: int) -> None:
        self.stored, self.total = stored, total

    def one_more(self, *_: object) -> None:
        self.stored += 1


@contextmanager
def resumable(tally: Tally, where: Path) -> Iterator[None]:
    """SIGINT, SIGTERM or SIGHUP inside the block (:mod:`arena.core.signals`): the block's ``finally`` clauses run
    (workers stopped, temporary files removed), then one line saying how much of the work is stored in
    ``where`` and that the same command resumes it, and the exit code of the signal (130, 143, 129)."""
    try:
        yield
    except Interrupted as interrupt:
        of = f" of {tally.total}" if tally.total is not None else ""
        stored = tally.stored if tally.recount is None else tally.recount()
        console.print(
            f"interrupted: {stored}{of} {tally.what} stored in {where}, rerun to resume",
            soft_wrap=True,
            highlight=False,
            markup=False,
        )
        raise typer.Exit(interrupt.exit_code) from None


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a :class:`~arena.core.errors.UserError` raised inside the block into :func:`fail`."""
    try:
        yield
    except UserError as error:
        fail(str(error))


def one_line_errors(command: Callable[..., Any]) -> Callable[..., Any]:
    """``command`` with :func:`user_errors` around all of it, so that a :class:`UserError` its own blocks do
    not catch (one raised while it writes its outputs at the end) is still one line and exit code 2; and a
    signal that no :func:`resumable` block reported (a command that stores nothing, as ``arena play``) is one
    ``interrupted`` line, which promises no stored work, and the signal's exit code.
    A closed standard output (its reader gone: ``| head -1``) ends the command quietly, as a Unix tool ends,
    with exit code :data:`BROKEN_PIPE_EXIT_CODE`. The signature is the command's (``functools.wraps``),
    which is what Typer reads its options from."""

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            with user_errors():
                return command(*args, **kwargs)
        except BrokenPipeError:  # the reader of stdout went away (`| head -1`): what is stored is kept
            _silence_stdout()
            raise typer.Exit(BROKEN_PIPE_EXIT_CODE) from None
        except OSError as error:  # a path too long for the filesystem, wherever it was first used
            if error.errno != errno.ENAMETOOLONG:
                raise
            fail(f"file name too long: {error.filename or 'a path given'}")
        except Interrupted as interrupt:
            error_console.print(f"interrupted ({interrupt})", highlight=False)  # a resumable block names what is stored
            raise typer.Exit(interrupt.exit_code) from None

    return run


def require_positive(**values: int) -> None:
    """Refuse counts below 1 (``--games 0``), or above their :data:`~arena.core.bounds.BOUNDS`, with one line
    naming the option."""
    for name, value in values.items():
        if (problem := count_problem(name, value)) is not None:
            fail(f"--{name.replace('_', '-')} {problem}")


def number(text: str | float) -> float:
    """A float option's value (``typer.Option(parser=number)``): a numeral too large for a float is refused,
    shortened, instead of being read as ``inf``."""
    try:
        value = float(text)
    except ValueError:
        raise typer.BadParameter(f"{shortened(str(text))} is not a number") from None
    if isinstance(text, str) and overflowed(text, value):
        raise typer.BadParameter(f"{shortened(text.strip())} is too large")
    return value


def check_limits(**seconds: float) -> dict[str, float | None]:
    """Time limits given in seconds (``act_timeout=30``), 0 meaning none (None); one out of its bounds
    (:func:`~arena.core.bounds.timeout_problem`) is refused with one line naming the option."""
    limits: dict[str, float | None] = {}
    for name, value in seconds.items():
        if (problem := timeout_problem(value)) is not None:
            fail(f"--{name.replace('_', '-')} {problem}")
        limits[name] = value or None
    return limits


def check_output(path: Path | None, overwrite: bool = False, stdout: bool = False) -> None:
    """Make sure ``path`` can be written before any work starts, and never replace earlier results
    unless ``overwrite`` is given; only a regular file is ever replaced (:mod:`arena.core.files`).
    ``stdout``: the option takes ``-``, standard output (:data:`STDOUT`)."""
    if path is None:
        return
    if path == STDOUT:
        if not stdout:
            fail("this output cannot go to standard output ('-'); give a file")
        return
    if path.is_dir():
        fail(f"{path} is a directory, not a file")
    with user_errors():
        check_replaceable(path)
    if path.exists() and not overwrite:
        fail(f"{path} already exists; pass --overwrite to replace it")
    parent = path.parent
    if (problem := folder_problem(path)) is not None:
        fail(f"cannot write {path}: {problem}")
    if not os.access(parent, os.W_OK):
        fail(f"cannot write {path}: directory {parent} is not writable")


def check_distinct(paths: dict[str, Path | None]) -> None:
    """Refuse two of a command's files (its outputs, its results file), given by the options that name
    them (``{"--json": ..., "--db": ...}``), that are one file: the later write would replace the earlier,
    or the results."""
    seen: dict[str, str] = {}
    for option, path in paths.items():
        if path is None:
            continue
        key = str(STDOUT) if path == STDOUT else os.path.realpath(path)
        if key in seen:
            fail(f"{seen[key]} and {option} are the same file ({path}); give each its own")
        seen[key] = option


def _silence_stdout() -> None:
    """Standard output, whose reader went away, pointed at the null device: what is still buffered for it is
    dropped at exit instead of raising again."""
    with_file = sys.__stdout__
    if with_file is not None:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, with_file.fileno())
        os.close(null)


def reserve_stdout(*paths: Path | None) -> None:
    """When an output goes to standard output (``--json -``), keep standard output for it alone: every status
    line, table and progress bar goes to stderr, and so does whatever else writes to stdout (a player's
    prints, here or in a worker process, which inherits the file descriptor); the output is written to the
    standard output the command started with (:func:`write_stdout`)."""
    global _reserved
    if _reserved is not None or not any(path == STDOUT for path in paths):
        return
    console.stderr = True
    sys.stdout.flush()
    try:
        descriptor = sys.stdout.fileno()
    except (AttributeError, io.UnsupportedOperation):  # a stream that is not a file (a test's runner)
        _reserved, sys.stdout = sys.stdout, sys.stderr
        return
    _reserved = os.fdopen(os.dup(descriptor), "w", encoding=sys.stdout.encoding, errors="replace")
    os.dup2(sys.stderr.fileno(), descriptor)


def write_stdout(text: str) -> None:
    """An output given as ``-``, written (and flushed) to the standard output :func:`reserve_stdout` kept
    for it."""
    output: TextIO = sys.stdout if _reserved is None else _reserved
    output.write(text)
    output.flush()


def write_json_output(path: Path | None, payload: dict[str, Any], what: str = "results") -> None:
    """``--json PATH``: the document written atomically (and a line saying so), or to stdout for ``-``."""
    if path is None:
        return
    if path == STDOUT:
        write_stdout(json_document(payload) + "\n")
        return
    with user_errors():
        write_json(path, payload)
    console.print(f"{what} written to {escape(str(path))}", highlight=False, soft_wrap=True)


OPENINGS_HELP = (
    "Where games start: none (the power-on position, the paper's protocol), noop[:K] (0..K no-op frames, "
    "the Atari evaluation protocol; K=30) or random[:K] (K random moves of both paddles; K=8)."
)
TIMING_HELP = (
    "Two-player timing: fair (the players decide in turn, the left one a frame after the right one, so both "
    "seats are the same game) or simultaneous (pong_v3's: both decide on the same frame; the right seat is favoured)."
)
STICKY_HELP = "Sticky actions: ALE's repeat_action_probability (0.25 in Machado et al. 2018; 0: deterministic)."
RULES_PANEL = "Game rules"
# The options of the game's rules (tournaments.play.rules.GameRules): option parameter -> GameRules field.
RULE_FIELDS = {"points": "points_to_win", "max_steps": "max_steps", "openings": "openings", "sticky": "sticky",
               "timing": "timing"}  # fmt: skip


def game_rules(options: dict[str, Any]) -> GameRules:
    """The game's rules the options (by their parameters' names, :data:`RULE_FIELDS`) give, as one value;
    one that is wrong is refused in one line naming its option (``--points must be at least 1, got 0``)."""
    from tournaments.play.rules import ConfigError, GameRules

    try:
        return GameRules(**{RULE_FIELDS[name]: value for name, value in options.items()})
    except ConfigError as error:
        option = {field: name for name, field in RULE_FIELDS.items()}.get(error.field or "", error.field or "")
        fail(f"--{option.replace('_', '-')} {error.problem}")


def option_group(
    parameter: str, options: dict[str, tuple[Any, Any]], make: Callable[[dict[str, Any]], Any]
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """A decorator: the command's keyword-only ``parameter`` given as the options ``options`` (each option
    parameter's name: its annotation and default), and handed to the command as one value, ``make`` of the
    options' values by name. Typer reads the options from the wrapper's ``__signature__``, where they stand in
    for ``parameter``."""

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        signature = inspect.signature(command)
        added = [
            inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=annotation)
            for name, (annotation, default) in options.items()
        ]
        kept = [option for option in signature.parameters.values() if option.name != parameter]

        @functools.wraps(command)
        def run(*args: Any, **kwargs: Any) -> Any:
            given = {name: kwargs.pop(name) for name in options}
            return command(*args, **{parameter: make(given)}, **kwargs)

        run.__signature__ = signature.replace(parameters=[*kept, *added])  # type: ignore[attr-defined]
        run.__annotations__ = {key: value for key, value in command.__annotations__.items() if key != parameter} | {
            name: annotation for name, (annotation, _) in options.items()
        }
        return run

    return decorate


def rule_options(default_openings: str = PAPER) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """The command's ``rules: GameRules`` parameter given as the options ``--points``, ``--max-steps``,
    ``--openings`` (by default ``default_openings``), ``--sticky`` and ``--timing`` in the ``Game rules``
    panel of its ``--help`` (:func:`option_group`, :func:`game_rules`)."""
    options = {
        "points": (Annotated[int, typer.Option(help=f"Points that win a game (21 in Atari Pong); 1-{BOUNDS['points']}.",
                                               rich_help_panel=RULES_PANEL)], 21),
        "max_steps": (Annotated[int, typer.Option(
            help=f"Step cap that truncates a game (its score so far counts); at most {BOUNDS['max_steps']}. Over "
            "16303, a rally still going there gives the left player every later point (docs/seats.md).",
            rich_help_panel=RULES_PANEL)], DEFAULT_MAX_STEPS),
        "openings": (Annotated[str, typer.Option(help=OPENINGS_HELP, rich_help_panel=RULES_PANEL)], default_openings),
        "sticky": (Annotated[float, typer.Option(parser=number, help=STICKY_HELP, rich_help_panel=RULES_PANEL)], 0.0),
        "timing": (Annotated[str, typer.Option(help=TIMING_HELP, rich_help_panel=RULES_PANEL)], "fair"),
    }  # fmt: skip
    return option_group("rules", options, game_rules)


# The options several commands share, declared once, as the type of their parameter (``seed: SeedOption = 0``).
SeedOption = Annotated[
    int, typer.Option(help="The seed every game's (or episode's) seed derives from: the same seed, the same results.")
]
JsonOption = Annotated[
    Path | None, typer.Option("--json", help="Write the results as JSON to this file ('-': stdout).")
]
OverwriteOption = Annotated[bool, typer.Option(help="Replace the output files given (never a results file).")]
WorkersOption = Annotated[int, typer.Option(help="Processes (or Ray CPUs) working at once.")]
DEFAULT_WORKERS = os.cpu_count() or 1  # every core
BackendOption = Annotated[str, typer.Option(help="Where the work runs: 'local' (process pool) or 'ray'.")]
AddressOption = Annotated[
    str | None, typer.Option(help="Ray cluster address (default: the one `ray start` runs here, else a local Ray).")
]
ActTimeoutOption = Annotated[
    float,
    typer.Option(
        parser=number,
        help="Seconds a player may take in one act() (or reset, learn, stats); over them its match fails. 0: no limit.",
    ),
]
MatchTimeoutOption = Annotated[
    float, typer.Option(parser=number, help="Seconds one match may take; over them it fails. 0: no limit.")
]
