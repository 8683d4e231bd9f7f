"""The ``dtclab`` command line."""

from __future__ import annotations

import contextlib
import signal
import sys
from pathlib import Path
from typing import Annotated, Callable, Iterator, List, Optional, Tuple

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from ..common.allocator import keep_freed_memory
from ..common.errors import DtclabInputError, DtclabRunError, Interrupted
from ..common.interrupts import STOP_SIGNALS, stop_signals_raise

try:  # typer >= 0.25 vendors click
    from typer._click.exceptions import NoArgsIsHelpError, UsageError
except ImportError:  # pragma: no cover - older typer on click
    from click.exceptions import NoArgsIsHelpError, UsageError  # type: ignore[assignment]
from ..input.scenario import load_scenario, parse_override

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Simulate, compare and tune direct torque control of electric drives (induction machines and PMSMs).",
)
_err = Console(stderr=True, markup=False)  # no markup: paths and keys may hold brackets
_out = Console(markup=False)

#: Exit codes: 0 done, 1 a run that could not finish, 2 bad input (or usage), 128 + signal when
#: interrupted (130 SIGINT, 143 SIGTERM).
EXIT_RUN_ERROR, EXIT_INPUT_ERROR = 1, 2


def _print_version(value: bool) -> None:
    if value:
        from .. import __version__

        _out.print(f"dtclab {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_print_version, is_eager=True, help="Print dtclab's version and exit."),
    ] = False,
) -> None:
    """Simulate, compare and tune direct torque control of electric drives (induction machines and PMSMs)."""


class RateColumn(ProgressColumn):
    """Items per second of a task."""

    def render(self, task) -> Text:
        speed = task.finished_speed or task.speed
        return Text("" if speed is None else f"{speed:,.1f}/s", style="progress.data.speed")


def progress_bar() -> Progress:
    """A rich progress bar on stderr: done / total, rate, elapsed and remaining time."""
    return Progress(
        TextColumn("{task.description}", style="bold", markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        RateColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=_err,
        transient=True,
        disable=not _err.is_terminal,
    )  # (no bar in logs and pipes, where it cannot redraw)


class Steps:
    """One task of a progress bar: the periods (or runs, or points) done, then — the bar at its
    end — what is still going on (the metrics, each file written). Every step is also a point
    where a stop signal whose first exception was dropped is raised again (``check``)."""

    def __init__(
        self, bar: Progress, label: str, total: "int | None", after: str, check: Callable[[], None] = lambda: None
    ) -> None:
        self.bar, self.label, self.after, self.check = bar, label, after, check
        self.task = bar.add_task(label, total=total)

    def progress(self, done: int, total: int) -> None:
        """Progress callback (done, total); at the end the bar says what follows."""
        self.check()
        self.bar.update(
            self.task,
            completed=done,
            total=total,
            description=f"{self.label}: {self.after}" if done >= total else self.label,
        )

    def phase(self, what: str) -> None:
        """Say what is being done now."""
        self.check()
        self.bar.update(self.task, description=f"{self.label}: {what}")


def fail(exc: "DtclabInputError | DtclabRunError") -> None:
    """Print the one-line error and exit: code 2 for bad input, 1 for a run that could not finish."""
    _err.print(Text.assemble(("error: ", "bold red"), str(exc)), soft_wrap=True)
    raise typer.Exit(code=EXIT_INPUT_ERROR if isinstance(exc, DtclabInputError) else EXIT_RUN_ERROR)


def _nothing_written(exc: Interrupted) -> str:
    if exc.written:
        return f"interrupted after {', '.join(map(str, exc.written))} had been written whole"
    return "interrupted: nothing written"


class Command:
    """What a command's body tells :func:`guarded`: the results it has ``written`` (so that an
    interrupt after them says so), and ``check`` (raise a stop signal that arrived)."""

    def __init__(self, check: Callable[[], None]) -> None:
        self.written: list = []
        self.check = check


@contextlib.contextmanager
def guarded(interrupted: Callable[[Interrupted], str] = _nothing_written) -> Iterator[Command]:
    """Run a command's body: bad input is one line and exit 2, a run that cannot finish (or a
    file that cannot be written) one line and exit 1; SIGINT and SIGTERM unwind the body (every
    staging directory is removed), print ``interrupted(exc)`` and exit 130 or 143 — also when
    the signal's exception was dropped on the way and the body ran to its end."""
    with stop_signals_raise() as stops:
        cmd = Command(stops.check)
        written = cmd.written
        try:
            yield cmd
            stops.check()
        except (DtclabInputError, DtclabRunError) as exc:
            fail(exc)
        except KeyboardInterrupt as exc:  # Interrupted, or a SIGINT before the handlers were in place
            _stopped(exc if isinstance(exc, Interrupted) else Interrupted(signal.SIGINT), written, interrupted)
        except Exception as exc:
            # A stop signal's exception that C code turned into one of its own — "SystemError: …
            # returned a result with an exception set" (a compiled call returning), "ImportError:
            # initialization failed" (an extension module being imported, as matplotlib's Agg
            # backend when the first figure is drawn): with the signal recorded it is the interrupt.
            if stops.pending:
                _stopped(Interrupted(stops.pending[0]), written, interrupted)
            if isinstance(exc, OSError):  # e.g. a disk that fills up while the files are written
                where = f"{exc.filename}: " if exc.filename else ""
                fail(DtclabRunError(f"cannot write the result: {where}{exc.strerror or exc}"))
            raise


def _stopped(stop: Interrupted, written: list, interrupted: Callable[[Interrupted], str]) -> None:
    """Say that the command was stopped (``interrupted(stop)``, with the paths written whole) and
    exit 130 or 143."""
    stop.written.extend(p for p in written if p not in stop.written)
    _err.print(interrupted(stop), soft_wrap=True)
    raise typer.Exit(code=stop.exit_code) from None


def _print_warnings(metrics: dict) -> None:
    for text in metrics.get("warnings") or ():
        _err.print(Text.assemble(("warning: ", "bold yellow"), text), soft_wrap=True)


def _print_validity(metrics: dict) -> None:
    """An invalid run is a result: its reason, on the result's own output (stdout)."""
    if metrics.get("valid") is False:
        _out.print(Text.assemble(("invalid run: ", "bold"), metrics["invalid_reason"]), soft_wrap=True)


def _summary_line(m: dict) -> str:
    if m["torque_mean"] is None:  # an over-current trip before the metrics window (see the warning)
        return "no metrics: the run ended before operation.settle"
    speed = "" if m.get("speed_rms_error") is None else f"  |  speed rms error {m['speed_rms_error']:.3g} rpm"
    if m["ripple_factor"] is None:
        return f"ripple factor – (|mean torque| below the δ floor)  |  mean torque {m['torque_mean']:.3f} N·m{speed}"
    return (
        f"ripple factor {m['ripple_factor'] * 100:.1f} %  |  mean torque {m['torque_mean']:.3f} N·m  |  "
        f"rms torque error {m['torque_rms_error']:.4f} N·m  |  switching {m['switching_frequency_hz']:.0f} Hz{speed}"
    )


def _window_note(result) -> Optional[str]:
    """What the summary's numbers span where the metrics window holds a scheduled change."""
    from ..engine.events import window_events

    inside = window_events(result)
    if not inside:
        return None
    op = result.scenario.operation
    changes = ", ".join(f"{e.label} at {e.time:g} s" for e in inside)
    return (
        f"note: the metrics window {op.settle:g}–{op.duration:g} s contains {changes}: its torque and flux "
        "metrics span more than one operating point (operation.settle moves the window's start)"
    )


# -- the options several commands share ----------------------------------------------------------

#: ``dtclab run`` and ``dtclab tune``: the scenario file, its overrides, the waveform file's format.
ScenarioFile = Annotated[
    Optional[Path], typer.Argument(help="Scenario TOML file (default: the embedded Kaboli 2008 scenario).")
]
Overrides = Annotated[
    List[str], typer.Option("--set", help="Override a scenario key, e.g. --set control.kind=predictive.")
]
WaveformFormat = Annotated[
    str, typer.Option("--format", help="Waveform file: npz (numpy) or mat (MATLAB, scipy.io.savemat).")
]
#: ``dtclab sweep`` and ``dtclab compare``: where the runs are computed.
Workers = Annotated[
    Optional[int],
    typer.Option("--workers", min=0, help="Local worker processes (default: all cores; 0: compute in this process)."),
]
Scheduler = Annotated[Optional[str], typer.Option("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786.")]


def _replaced_out(kind: str):
    """The ``--out`` of a command whose result directory is replaced whole (``run``, ``tune``)."""
    return typer.Option("--out", help=f"Result directory (replaced only if dtclab {kind} wrote it).")


def _scenario(scenario: Optional[Path], sets: List[str]):
    """The scenario of ``dtclab run`` / ``tune``: the file (or the embedded default) with the
    ``--set`` overrides."""
    return load_scenario(scenario, dict(parse_override(item) for item in sets))


@app.command()
def run(
    scenario: ScenarioFile = None,
    set_: Overrides = [],  # noqa: B006 - typer's default, never mutated
    out: Annotated[Path, _replaced_out("run")] = Path("out/run"),
    fmt: WaveformFormat = "npz",
) -> None:
    """Simulate one scenario; write metrics.json, scenario.toml, waveforms.npz (or .mat) and torque.png."""
    from .runner import run_files, run_to_directory

    with guarded() as cmd:
        sc = _scenario(scenario, set_).resolved()
        with progress_bar() as bar:
            steps = Steps(
                bar, f"{sc.control.kind} @ {sc.operation.speed_rpm:g} rpm", sc.n_periods, "computing metrics", cmd.check
            )
            result = run_to_directory(sc, out, progress=steps.progress, fmt=fmt, phase=steps.phase, written=cmd.written)
        _print_warnings(result.metrics)
        _out.print(f"wrote {out}/ ({', '.join(run_files(fmt))})", soft_wrap=True)
        _print_validity(result.metrics)
        _out.print(_summary_line(result.metrics), highlight=False, soft_wrap=True)
        note = _window_note(result)
        if note is not None:
            _out.print(note, highlight=False, soft_wrap=True)


@app.command()
def tune(
    scenario: ScenarioFile = None,
    vary: str = typer.Option(..., "--vary", help="The scenario key to tune, e.g. control.torque_band."),
    range_: Tuple[float, float] = typer.Option(
        ..., "--range", help="LO HI: the values searched (their metrics must bracket the target)."
    ),
    target: str = typer.Option(..., "--target", help="METRIC=VALUE, e.g. switching_frequency_hz=1000."),
    rtol: float = typer.Option(0.01, "--rtol", help="Stop within this relative distance of the target."),
    set_: Overrides = [],  # noqa: B006 - typer's default, never mutated
    out: Annotated[Path, _replaced_out("tune")] = Path("out/tune"),
    fmt: WaveformFormat = "npz",
) -> None:
    """Find the value of one key at which a metric reaches a target (e.g. the band for a switching frequency)."""
    from ..runs.tuning import tune as search
    from .runner import run_files, tuning_to_directory

    with guarded() as cmd:
        metric, value = parse_override(target) if "=" in target else (target, None)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DtclabInputError(
                "--target", f"expected METRIC=NUMBER, e.g. switching_frequency_hz=1000, got {target!r}"
            )
        sc = _scenario(scenario, set_)
        with progress_bar() as bar:  # its line appears with the first run: input errors come before it
            task = bar.add_task("tuning", total=None, visible=False)
            final: dict = {}

            def progress(n: int, v: float, m: float) -> None:
                cmd.check()
                bar.update(task, completed=n, visible=True, description=f"{vary} = {v:.6g} → {metric} = {m:.6g}")

            def searched():
                return search(sc, vary, range_, metric, float(value), rtol=rtol, progress=progress)

            def final_run(done: int, total: int) -> None:
                if "steps" not in final:
                    bar.update(task, visible=False)
                    final["steps"] = Steps(bar, "final run", total, "computing metrics", cmd.check)
                final["steps"].progress(done, total)

            def phase(what: str) -> None:
                if "steps" in final:
                    final["steps"].phase(what)

            found, result = tuning_to_directory(
                searched, out, progress=final_run, fmt=fmt, phase=phase, written=cmd.written
            )
        _print_warnings(result.metrics)
        runs = len(found.evaluations)
        invalid = sum(bool(why) for why in found.invalid)
        if invalid:
            _out.print(
                f"{invalid} of the {runs} runs of the search were invalid (never an answer; see tune.json)",
                soft_wrap=True,
            )
        _out.print(
            f"{vary} = {found.value:.6g} gives {metric} = {found.achieved:.6g} (target {found.target:g}; "
            f"{found.verdict}) after {runs} run{'s' if runs > 1 else ''}",
            highlight=False,
            soft_wrap=True,
        )
        _out.print(
            f"wrote {out}/ (tune.json, tune.png, and the tuned run: {', '.join(run_files(fmt))})", soft_wrap=True
        )


@app.command()
def reproduce(
    study: Optional[str] = typer.Argument(None, help="Study to run: kaboli2008 or shyu2010 (default: all)."),
    out: Path = typer.Option(Path("out"), "--out", help="Parent directory; each study writes OUT/<study>/."),
) -> None:
    """Reproduce a paper's study: results.json, table.md and figures in OUT/<study>/ (all studies, or none)."""
    from ..studies import STUDIES
    from ..studies.common import reproduce as run_studies

    names = list(STUDIES) if study is None else [study]
    with guarded() as cmd:
        for name in names:
            if name not in STUDIES:
                raise DtclabInputError("study", f"unknown study {name!r}; allowed: {', '.join(STUDIES)}")
        with progress_bar() as bar:
            steps = {name: Steps(bar, name, STUDIES[name].n_runs(), "tables and figures", cmd.check) for name in names}
            run_studies(
                {name: STUDIES[name] for name in names},
                out,
                progress=lambda name, done, total: steps[name].progress(done, total),
                written=cmd.written,
            )
        for name in names:
            text = (out / name / "table.md").read_text(encoding="utf-8")
            header, rows = first_table(text)
            print_table(text.splitlines()[0].lstrip("# "), header, rows)
            _out.print(f"wrote {out / name}/ — details in {out / name / 'table.md'}\n", soft_wrap=True)


def _sweep_interrupted(state: dict, out: Path) -> Callable[[Interrupted], str]:
    def say(exc: Interrupted) -> str:
        if "total" in state:
            return (
                f"interrupted: {state['done']} of {state['total']} points stored in {out}; run the same command "
                "again to compute the rest"
            )
        return "interrupted before computing began: no point stored; run the same command again"

    return say


@app.command()
def sweep(
    sweep_file: Path = typer.Argument(
        ..., help=escape("Sweep TOML: a [base] scenario and [axes] (grid) or [[points]].")
    ),  # (escaped: rich markup would read the tables' names as tags and drop them)
    out: Path = typer.Option(Path("out/sweep"), "--out", help="Result directory (resumable)."),
    workers: Workers = None,
    scheduler: Scheduler = None,
) -> None:
    """Run every point of a sweep; writes OUT/results.parquet. Re-running resumes where it stopped."""
    from ..input.sweepspec import load_sweep
    from ..runs.sweep import run_sweep

    state: dict = {}
    with guarded(_sweep_interrupted(state, out)) as cmd, progress_bar() as bar:

        def start(done: int, total: int) -> None:
            state.update(
                done=done, total=total, steps=Steps(bar, "sweep", total, f"writing {out}/results.parquet", cmd.check)
            )
            state["steps"].progress(done, total)

        def progress(done: int, total: int) -> None:
            state["done"] = done
            state["steps"].progress(done, total)

        spec = load_sweep(sweep_file)
        path = run_sweep(spec, out, workers=workers, scheduler=scheduler, start=start, progress=progress)
        bar.stop()
        _out.print(f"wrote {path} ({len(spec.points)} points; swept: {', '.join(spec.swept_keys)})", soft_wrap=True)


def _frequencies(text: Optional[str]) -> Optional[tuple]:
    """``--at 1000,2000,5000`` as a tuple of frequencies [Hz] (None when not given)."""
    if text is None:
        return None
    try:
        values = tuple(sorted(float(v) for v in text.split(",")))
    except ValueError:
        values = ()
    if not values or not all(0 < v < float("inf") for v in values):
        raise DtclabInputError(
            "--at", f"must be frequencies [Hz] > 0 separated by commas, e.g. 1000,2000,5000; got {text!r}"
        )
    return values


def _compare_interrupted(state: dict, out: Path) -> Callable[[Interrupted], str]:
    def say(exc: Interrupted) -> str:
        from ..runs.store import count_points

        return (
            f"interrupted ({state.get('what', 'before computing began')}): {count_points(out)} runs are stored "
            f"in {out}; run the same command again to continue"
        )

    return say


@app.command()
def compare(
    compare_file: Path = typer.Argument(
        ...,
        help="Compare TOML: a base scenario, the compare settings, the controllers (each with its "
        "knob and range) and the axes of operating points.",
    ),
    out: Path = typer.Option(Path("out/compare"), "--out", help="Result directory (resumable)."),
    workers: Workers = None,
    scheduler: Scheduler = None,
    at: Optional[str] = typer.Option(
        None,
        "--at",
        help="Table frequencies [Hz], e.g. 1000,2000,5000 "
        "(default: compare.at, else 1-2-5 values in the requested range).",
    ),
) -> None:
    """Sample every controller's knob along its trade-off curve at every operating point; writes
    OUT/results.parquet, fronts.parquet, table.md and figures. Re-running resumes where it stopped."""
    from ..figures.tradeoff import write_figures
    from ..input.comparespec import check_at, load_compare
    from ..runs.compare import run_compare

    state: dict = {}
    with guarded(_compare_interrupted(state, out)) as cmd, progress_bar() as bar:

        def progress(done: int, total: int, what: str) -> None:
            cmd.check()
            if "task" not in state:
                state["task"] = bar.add_task(what, total=total)
            state.update(done=done, what=what)
            bar.update(state["task"], completed=done, total=total, description=what)

        values = _frequencies(at)
        spec = load_compare(compare_file)
        check_at(values, spec.f_range, "--at")
        result = run_compare(spec, out, workers=workers, scheduler=scheduler, at=values, progress=progress)
        progress(0, 1, "drawing the figures")
        figures = write_figures(result)
        bar.stop()
        block = result.tables["bases"][0]
        table = Table(
            title=f"ripple_factor at equal switching frequency (details in {out / 'table.md'})", title_style="bold"
        )
        for head in ("operating point", "f_sw [Hz]", "ranking (lowest first)"):
            table.add_column(head, overflow="fold")
        for cell in block["tables"][0]["cells"]:
            table.add_row(result.op_label(cell["op"]), f"{cell['at']:g}", cell["ranking"] or "–")
        _out.print(table)
        _out.print(
            f"wrote {out}/ ({len(result.rows)} runs: results.parquet, fronts.parquet, table.md, table.json, "
            f"{len(figures)} figures)",
            soft_wrap=True,
        )


@app.command()
def report(
    directory: Path = typer.Argument(..., help="A run, tune, reproduce, sweep or compare result directory."),
) -> None:
    """Write DIRECTORY/report.html: one self-contained page with figures, tables and scenarios."""
    from .report import write_report

    with guarded() as cmd:
        with progress_bar() as bar:
            task = bar.add_task("report", total=None)

            def progress(done: int, total: int, what: str) -> None:
                cmd.check()
                bar.update(task, completed=done, total=total, description=what)

            path = write_report(directory, progress=progress)
        cmd.written.append(path)
        _out.print(f"wrote {path}", soft_wrap=True)


@app.command()
def presets() -> None:
    """List the machine presets: their parameters and where the numbers come from."""
    from ..model.machine import machine_preset, preset_names, preset_source
    from ..model.pmsm import pmsm_preset_names

    names = preset_names()
    machines = [machine_preset(name) for name in names]
    params = (
        ("Rs", "Ω"),
        ("Rr", "Ω"),
        ("Ls", "H"),
        ("Lr", "H"),
        ("Lm", "H"),
        ("pp", ""),
        ("psi_nom", "Wb"),
        ("T_nom", "N·m"),
        ("I_nom", "A rms"),
        ("J", "kg·m²"),
        ("B", "N·m·s/rad"),
    )
    rows = [[f"{p} [{u}]" if u else p, *(f"{getattr(m, p):g}" for m in machines)] for p, u in params]
    print_table("induction-machine presets (machine.preset)", ["parameter", *names], rows)
    pmsm_names = pmsm_preset_names()
    pmsms = [machine_preset(name) for name in pmsm_names]
    pmsm_params = (
        ("Rs", "Ω"),
        ("Ld", "H"),
        ("Lq", "H"),
        ("psi_f", "Wb"),
        ("pp", ""),
        ("T_nom", "N·m"),
        ("I_nom", "A rms"),
        ("V_nom", "V rms"),
        ("f_nom", "Hz"),
        ("P_nom", "W"),
        ("J", "kg·m²"),
        ("B", "N·m·s/rad"),
    )
    rows = [[f"{p} [{u}]" if u else p, *(f"{getattr(m, p):g}" for m in pmsms)] for p, u in pmsm_params]
    _out.print("")
    print_table("PMSM presets (machine.preset)", ["parameter", *pmsm_names], rows)
    for name in [*names, *pmsm_names]:
        _out.print(Text.assemble((name, "bold"), f": {preset_source(name)}"), soft_wrap=not _out.is_terminal)


@app.command()
def devices(
    name: Annotated[
        Optional[str],
        typer.Argument(help="One library part (inverter.device = NAME): each of its numbers beside its source."),
    ] = None,
) -> None:
    """List the inverter device library (inverter.device): every part's numbers and where each comes from."""
    from ..model.devices import device_names, library_device
    from .devicetable import device_rows, source_rows

    try:
        parts = [library_device(name)] if name is not None else [library_device(n) for n in device_names()]
    except DtclabInputError as exc:
        fail(exc)
    if name is not None:
        part = parts[0]
        _out.print(Text.assemble((part.name, "bold"), f": {part.title}"), soft_wrap=not _out.is_terminal)
        print_table(
            f"{part.name} (inverter.device = {part.name!r})", ["parameter", "value", "source"], source_rows(part)
        )
        return
    print_table("inverter devices (inverter.device)", ["parameter", *(p.name for p in parts)], device_rows(parts))
    for part in parts:
        _out.print(Text.assemble((part.name, "bold"), f": {part.title}"), soft_wrap=not _out.is_terminal)
        for key, where in source_rows(part, values=False):
            _out.print(f"  {key}: {where}", soft_wrap=not _out.is_terminal, highlight=False)


# -- tables --------------------------------------------------------------------------------------


def first_table(markdown: str) -> tuple[list[str], list[list[str]]]:
    """The header and rows of the first Markdown table of a text."""
    rows = [ln for ln in markdown.split("\n\n", 3)[2].splitlines() if ln.startswith("|")]
    cells = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in rows]
    return cells[0], cells[2:]


def markdown_lines(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table with its columns padded to a common width (every cell whole)."""
    widths = [max(len(str(r[j])) if j < len(r) else 0 for r in [header, *rows]) for j in range(len(header))]
    widths = [max(w, 3) for w in widths]

    def line(cells) -> str:
        return "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"

    return [line(header), "| " + " | ".join("-" * w for w in widths) + " |", *(line(r) for r in rows)]


def print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    """Print a table: on a terminal as a rich table where it fits without wrapping a cell, else as
    one word-wrapped paragraph per row; elsewhere (a pipe, a file, a CI log) as a plain, padded
    Markdown table. Every word and number stays whole."""
    if not _out.is_terminal:
        _out.print(f"{title}\n", soft_wrap=True, highlight=False)
        for ln in markdown_lines(header, rows):
            _out.print(ln, soft_wrap=True, highlight=False)
        return
    widths = [max(len(str(c)) for c in [h, *(r[j] for r in rows if j < len(r))]) for j, h in enumerate(header)]
    if sum(widths) + 3 * len(widths) + 1 <= _out.width:
        table = Table(title=title, title_style="bold")
        for head in header:
            table.add_column(head, no_wrap=True)
        for row in rows:
            table.add_row(*row)
        _out.print(table)
        return
    _out.print(Text(title, style="bold"))
    for row in rows:
        _out.print("• " + "; ".join(f"{h}: {c}" for h, c in zip(header, row)), highlight=False)


def main() -> None:
    """Console-script entry point: usage errors, like input errors, are one line and exit 2;
    SIGINT and SIGTERM, from the moment the command line starts, end it with 130 or 143. The
    process keeps its freed memory for the next run (:mod:`dtclab.common.allocator`)."""
    keep_freed_memory()
    with stop_signals_raise():
        try:
            code = app(standalone_mode=False)
        except NoArgsIsHelpError as exc:
            _out.print(exc.format_message())
            sys.exit(0)
        except UsageError as exc:
            where = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx is not None else ""
            _err.print(
                Text.assemble(("error: ", "bold red"), " ".join(exc.format_message().split()), where), soft_wrap=True
            )
            sys.exit(EXIT_INPUT_ERROR)
        except (typer.Abort, KeyboardInterrupt) as exc:  # interrupted outside a command's body (parsing)
            cause = exc if isinstance(exc, Interrupted) else exc.__cause__ or exc.__context__
            signum = cause.signum if isinstance(cause, Interrupted) else signal.SIGINT
            _err.print(_nothing_written(Interrupted(signum)), soft_wrap=True)
            sys.exit(128 + signum)
    for s in STOP_SIGNALS:  # the command is done: a signal now only races with the exit; it changes nothing
        signal.signal(s, signal.SIG_IGN)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
