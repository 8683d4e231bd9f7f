"""The ``dtclab`` command line."""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import List, Optional, Tuple

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from ..common.errors import DtclabInputError, DtclabRunError

try:  # typer >= 0.25 vendors click
    from typer._click.exceptions import NoArgsIsHelpError, UsageError
except ImportError:  # pragma: no cover - older typer on click
    from click.exceptions import NoArgsIsHelpError, UsageError
from ..common.outdir import check_replaceable
from ..input.scenario import load_scenario, parse_override

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Simulate, compare and tune direct torque control of induction-motor drives.")
_err = Console(stderr=True, markup=False)  # no markup: paths and keys may hold brackets
_out = Console(markup=False)


@app.callback()
def _root() -> None:
    """Simulate, compare and tune direct torque control of induction-motor drives."""


class RateColumn(ProgressColumn):
    """Items per second of a task."""

    def render(self, task) -> Text:
        speed = task.finished_speed or task.speed
        return Text("" if speed is None else f"{speed:,.1f}/s", style="progress.data.speed")


def progress_bar() -> Progress:
    """A rich progress bar on stderr: done / total, rate, elapsed and remaining time."""
    return Progress(TextColumn("{task.description}", style="bold", markup=False), BarColumn(), MofNCompleteColumn(),
                    RateColumn(), TimeElapsedColumn(), TimeRemainingColumn(), console=_err, transient=True,
                    disable=not _err.is_terminal)  # (no bar in logs and pipes, where it cannot redraw)


def fail(exc: "DtclabInputError | DtclabRunError") -> None:
    """Print the one-line error and exit: code 2 for bad input, 1 for a run that could not finish."""
    _err.print(Text.assemble(("error: ", "bold red"), str(exc)), soft_wrap=True)
    raise typer.Exit(code=2 if isinstance(exc, DtclabInputError) else 1)


@app.command()
def run(
    scenario: Optional[Path] = typer.Argument(None, help="Scenario TOML file (default: the embedded Kaboli 2008 scenario)."),
    set_: List[str] = typer.Option([], "--set", help="Override a scenario key, e.g. --set control.kind=predictive."),
    out: Path = typer.Option(Path("out/run"), "--out", help="Result directory."),
) -> None:
    """Simulate one scenario; write metrics.json, scenario.toml, waveforms.npz and torque.png."""
    from .runner import run_to_directory

    try:
        overrides = dict(parse_override(item) for item in set_)
        sc = load_scenario(scenario, overrides).resolved()
        check_replaceable(out.resolve())
        with progress_bar() as bar:
            task = bar.add_task(f"{sc.control.kind} @ {sc.operation.speed_rpm:g} rpm", total=sc.n_periods)
            result = run_to_directory(sc, out, progress=lambda done, total: bar.update(task, completed=done))
    except DtclabInputError as exc:
        fail(exc)
    m = result.metrics
    _out.print(f"wrote {out}/ (metrics.json, scenario.toml, waveforms.npz, torque.png)")
    _out.print(
        f"ripple factor {m['ripple_factor'] * 100:.1f} %  |  mean torque {m['torque_mean']:.3f} N·m  |  "
        f"rms torque error {m['torque_rms_error']:.4f} N·m  |  switching {m['switching_frequency_hz']:.0f} Hz"
        if m["ripple_factor"] is not None else f"mean torque {m['torque_mean']:.3f} N·m", highlight=False,
        soft_wrap=True)


@app.command()
def tune(
    scenario: Optional[Path] = typer.Argument(None, help="Scenario TOML file (default: the embedded Kaboli 2008 scenario)."),
    vary: str = typer.Option(..., "--vary", help="The scenario key to tune, e.g. control.torque_band."),
    range_: Tuple[float, float] = typer.Option(..., "--range", help="LO HI: the values searched (their metrics must bracket the target)."),
    target: str = typer.Option(..., "--target", help="METRIC=VALUE, e.g. switching_frequency_hz=1000."),
    rtol: float = typer.Option(0.01, "--rtol", help="Stop within this relative distance of the target."),
    set_: List[str] = typer.Option([], "--set", help="Override a scenario key, e.g. --set control.kind=predictive."),
    out: Path = typer.Option(Path("out/tune"), "--out", help="Result directory."),
) -> None:
    """Find the value of one key at which a metric reaches a target (e.g. the band for a switching frequency)."""
    from .runner import tuning_to_directory
    from ..runs.tuning import tune as search

    try:
        overrides = dict(parse_override(item) for item in set_)
        metric, value = parse_override(target) if "=" in target else (target, None)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DtclabInputError("--target", f"expected METRIC=NUMBER, e.g. switching_frequency_hz=1000, got {target!r}")
        sc = load_scenario(scenario, overrides)
        check_replaceable(out.resolve())
        with progress_bar() as bar:  # its line appears with the first run: input errors come before it
            task = bar.add_task("tuning", total=None, visible=False)

            def progress(n: int, v: float, m: float) -> None:
                bar.update(task, completed=n, visible=True, description=f"{vary} = {v:.6g} → {metric} = {m:.6g}")

            found = search(sc, vary, range_, metric, float(value), rtol=rtol, progress=progress)
            bar.update(task, description="final run", completed=0, total=found.scenario.n_periods)
            tuning_to_directory(found, out, progress=lambda done, total: bar.update(task, completed=done))
    except DtclabInputError as exc:
        fail(exc)
    runs = len(found.evaluations)
    _out.print(f"{vary} = {found.value:.6g} gives {metric} = {found.achieved:.6g} (target {found.target:g}; "
               f"{found.verdict}) after {runs} run{'s' if runs > 1 else ''}", highlight=False, soft_wrap=True)
    _out.print(f"wrote {out}/ (tune.json, tune.png, and the tuned run: metrics.json, scenario.toml, waveforms.npz, "
               "torque.png)", soft_wrap=True)


@app.command()
def reproduce(
    study: Optional[str] = typer.Argument(None, help="Study to run: kaboli2008 or shyu2010 (default: all)."),
    out: Path = typer.Option(Path("out"), "--out", help="Parent directory; each study writes OUT/<study>/."),
) -> None:
    """Reproduce a paper's study: results.json, table.md and figures in OUT/<study>/."""
    from ..studies import STUDIES

    names = list(STUDIES) if study is None else [study]
    try:
        for name in names:
            if name not in STUDIES:
                raise DtclabInputError("study", f"unknown study {name!r}; allowed: {', '.join(STUDIES)}")
        with progress_bar() as bar:
            for name in names:
                mod = STUDIES[name]
                task = bar.add_task(name, total=mod.n_runs())
                mod.run(out, progress=lambda done, total, task=task: bar.update(task, completed=done))
    except DtclabInputError as exc:
        fail(exc)
    for name in names:
        text = (out / name / "table.md").read_text(encoding="utf-8")
        _out.print(first_table(text, title=text.splitlines()[0].lstrip("# ")))
        _out.print(f"wrote {out / name}/ — details in {out / name / 'table.md'}\n")


@app.command()
def sweep(
    sweep_file: Path = typer.Argument(..., help="Sweep TOML: a [base] scenario and [axes] (grid) or [[points]]."),
    out: Path = typer.Option(Path("out/sweep"), "--out", help="Result directory (resumable)."),
    workers: Optional[int] = typer.Option(None, "--workers", min=0,
                                          help="Local worker processes (default: all cores; 0: compute in this process)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address, e.g. tcp://host:8786."),
) -> None:
    """Run every point of a sweep; writes OUT/results.parquet. Re-running resumes where it stopped."""
    from ..runs.sweep import run_sweep
    from ..input.sweepspec import load_sweep

    bar = progress_bar()
    state = {"done": 0, "total": 0}

    def start(done: int, total: int) -> None:
        state.update(done=done, total=total)
        bar.start()
        state["task"] = bar.add_task("sweep", total=total, completed=done)

    def progress(done: int, total: int) -> None:
        state["done"] = done
        bar.update(state["task"], completed=done)

    def terminate(signum, frame):  # SIGTERM: unwind like Ctrl-C, so finished points are committed
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        spec = load_sweep(sweep_file)
        path = run_sweep(spec, out, workers=workers, scheduler=scheduler, start=start, progress=progress)
    except (DtclabInputError, DtclabRunError) as exc:
        bar.stop()
        fail(exc)
    except KeyboardInterrupt:
        bar.stop()
        if "task" in state:
            _err.print(f"interrupted: {state['done']} of {state['total']} points are stored in {out}; run the "
                       "same command again to compute the rest", soft_wrap=True)
        else:
            _err.print("interrupted before computing began; run the same command again", soft_wrap=True)
        raise typer.Exit(code=130) from None
    finally:
        bar.stop()
        signal.signal(signal.SIGTERM, previous)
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
        raise DtclabInputError("--at", f"must be frequencies [Hz] > 0 separated by commas, e.g. 1000,2000,5000; "
                               f"got {text!r}")
    return values


@app.command()
def compare(
    compare_file: Path = typer.Argument(..., help="Compare TOML: a base scenario, the compare settings, the controllers (each with its "
                                       "knob and range) and the axes of operating points."),
    out: Path = typer.Option(Path("out/compare"), "--out", help="Result directory (resumable)."),
    workers: Optional[int] = typer.Option(None, "--workers", min=0,
                                          help="Local worker processes (default: all cores; 0: compute in this process)."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Dask scheduler address, e.g. tcp://host:8786."),
    at: Optional[str] = typer.Option(None, "--at", help="Table frequencies [Hz], e.g. 1000,2000,5000 "
                                     "(default: compare.at, else 1-2-5 values in the requested range)."),
) -> None:
    """Sample every controller's knob along its trade-off curve at every operating point; writes
    OUT/results.parquet, fronts.parquet, table.md and figures. Re-running resumes where it stopped."""
    from ..figures.tradeoff import write_figures
    from ..input.comparespec import load_compare
    from ..runs.compare import run_compare

    bar = progress_bar()
    state: dict = {}

    def progress(done: int, total: int, what: str) -> None:
        if "task" not in state:
            bar.start()
            state["task"] = bar.add_task(what, total=total)
        state.update(done=done, what=what)
        bar.update(state["task"], completed=done, total=total, description=what)

    def terminate(signum, frame):  # SIGTERM: unwind like Ctrl-C, so finished runs are committed
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        values = _frequencies(at)
        spec = load_compare(compare_file)
        result = run_compare(spec, out, workers=workers, scheduler=scheduler, at=values, progress=progress)
        progress(0, 1, "drawing the figures")
        figures = write_figures(result)
    except (DtclabInputError, DtclabRunError) as exc:
        bar.stop()
        fail(exc)
    except KeyboardInterrupt:
        bar.stop()
        from ..runs.store import count_points

        _err.print(f"interrupted ({state.get('what', 'before computing began')}): {count_points(out)} runs are stored "
                   f"in {out}; run the same command again to continue", soft_wrap=True)
        raise typer.Exit(code=130) from None
    finally:
        bar.stop()
        signal.signal(signal.SIGTERM, previous)
    block = result.tables["bases"][0]
    table = Table(title=f"ripple_factor at equal switching frequency (details in {out / 'table.md'})",
                  title_style="bold")
    for head in ("operating point", "f_sw [Hz]", "ranking (lowest first)"):
        table.add_column(head, overflow="fold")
    for cell in block["tables"][0]["cells"]:
        table.add_row(result.op_label(cell["op"]), f"{cell['at']:g}", cell["ranking"] or "–")
    _out.print(table)
    _out.print(f"wrote {out}/ ({len(result.rows)} runs: results.parquet, fronts.parquet, table.md, table.json, "
               f"{len(figures)} figures)", soft_wrap=True)


@app.command()
def report(directory: Path = typer.Argument(..., help="A run, reproduce, sweep or compare result directory.")) -> None:
    """Write DIRECTORY/report.html: one self-contained page with figures, tables and scenarios."""
    from .report import write_report

    try:
        with progress_bar() as bar:
            task = bar.add_task("report", total=None)
            path = write_report(directory, progress=lambda done, total, what: bar.update(
                task, completed=done, total=total, description=what))
    except DtclabInputError as exc:
        fail(exc)
    _out.print(f"wrote {path}", soft_wrap=True)


@app.command()
def presets() -> None:
    """List the machine presets: their parameters and where the numbers come from."""
    from ..model.machine import machine_preset, preset_names, preset_source

    table = Table(title="machine presets (machine.preset)", title_style="bold")
    table.add_column("preset", no_wrap=True)
    for head in ("Rs [Ω]", "Rr [Ω]", "Ls [H]", "Lr [H]", "Lm [H]", "pp", "ψ_nom [Wb]", "T_nom [N·m]"):
        table.add_column(head, no_wrap=True)
    for name in preset_names():
        m = machine_preset(name)
        table.add_row(name, *(f"{v:.4g}" for v in (m.Rs, m.Rr, m.Ls, m.Lr, m.Lm, m.pp, m.psi_nom, m.T_nom)))
    _out.print(table)
    for name in preset_names():
        _out.print(Text.assemble((name, "bold"), f": {preset_source(name)}"), soft_wrap=True)


def first_table(markdown: str, title: str = "") -> Table:
    """The first Markdown table of a text as a rich table (for the terminal)."""
    rows = [ln for ln in markdown.split("\n\n", 3)[2].splitlines() if ln.startswith("|")]
    cells = [[c.strip() for c in ln.strip("|").split("|")] for ln in rows]
    table = Table(title=title, title_style="bold")
    for head in cells[0]:
        table.add_column(head, overflow="fold")
    for row in cells[2:]:
        table.add_row(*row)
    return table


def main() -> None:
    """Console-script entry point: usage errors, like input errors, are one line and exit 2."""
    try:
        code = app(standalone_mode=False)
    except NoArgsIsHelpError as exc:
        _out.print(exc.format_message())
        sys.exit(0)
    except UsageError as exc:
        where = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx is not None else ""
        _err.print(Text.assemble(("error: ", "bold red"), " ".join(exc.format_message().split()), where),
                   soft_wrap=True)
        sys.exit(2)
    except typer.Abort:
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
