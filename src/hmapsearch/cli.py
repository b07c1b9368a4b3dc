"""The command line: ``hmapsearch demo | run | mc | reproduce``. No logic of its own.

Whatever goes wrong, the user gets one ``hmapsearch: error: ...`` line and exit code 2: bad
input, an OS error (a full disk, a file-size limit, a read-only folder, a closed pipe), a
damaged Numba cache. SIGTERM and SIGHUP stop a run as Ctrl-C does. Output options are checked
before any trial runs.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator
from pathlib import Path

from hmapsearch.errors import HmapsearchError


class _Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: handled like Ctrl-C, with the signal's exit code."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _demo(args: argparse.Namespace) -> int:
    from hmapsearch import demo
    from hmapsearch.outputs import check_output_dir

    check_output_dir(args.out, "--out")
    return demo.run_demo(Path(args.out))


def _run(args: argparse.Namespace) -> int:
    from hmapsearch.outputs import check_output_dir
    from hmapsearch.runner import prepare, run_one, summary

    sc = prepare(args.scenario, variant=args.variant, planner=args.planner,
                 converging=args.converging, seed=args.seed)
    out = Path(args.out) if args.out else Path("out") / sc.name
    check_output_dir(out, "--out")
    setup, result, written = run_one(sc, out, gif=not args.no_gif)
    print(summary(sc, setup, result))
    for w in written:
        print(f"wrote {w}")
    return 0


def _mc(args: argparse.Namespace) -> int:
    import json

    from hmapsearch.experiment import format_table, run_experiment
    from hmapsearch.scenario import load_scenario

    _check_mc_outputs(args)
    sc = load_scenario(args.scenario)
    if args.seed is not None:
        sc = sc.override({"run.seed": args.seed})
    res = run_experiment(sc, trials=args.trials, variants=args.variant, workers=args.workers,
                         store=args.store, dask=args.dask, progress=not args.no_progress)
    if args.json:
        data = {"scenario": sc.name, "variants": [v.as_dict() for v in res.variants]}
        print(json.dumps(data, indent=1))
    else:
        print(format_table(res))
        print(f"{res.ran} trial(s) run, {res.skipped} taken from the store, "
              f"{res.wall_s:.1f} s wall")
    if args.csv or args.parquet:
        _export(args.store, sc, args.csv, args.parquet, args.trials)
    return 0


def _check_mc_outputs(args: argparse.Namespace) -> None:
    """Before any trial: the export options make sense and their files can be written."""
    from hmapsearch.outputs import check_output_file

    if (args.csv or args.parquet) and args.store is None:
        raise HmapsearchError("--csv and --parquet export a --store: give one")
    if args.store is not None and not Path(args.store).is_file():
        check_output_file(args.store, "--store")
    for flag, path in (("--csv", args.csv), ("--parquet", args.parquet)):
        if path:
            check_output_file(path, flag)
    if args.parquet:
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise HmapsearchError("--parquet needs pyarrow: pip install 'hmapsearch[parquet]'")


def _export(store, sc, csv_path, parquet_path, trials) -> None:
    from hmapsearch.experiment import store_digest
    from hmapsearch.store import Store, export_csv, export_parquet

    db = Store(store, store_digest(sc), sc.name)
    try:
        if csv_path:
            print(f"wrote {export_csv(db.rows(trials=trials), csv_path)}")
        if parquet_path:
            print(f"wrote {export_parquet(db.rows(trials=trials), parquet_path)}")
    finally:
        db.close()


def _reproduce(args: argparse.Namespace) -> int:
    from hmapsearch.outputs import check_output_dir
    from hmapsearch.reproduce import reproduce

    check_output_dir(args.out, "--out")
    if args.store_dir:
        check_output_dir(args.store_dir, "--store-dir")
    text, written = reproduce(args.which, trials=args.trials, out=Path(args.out),
                              workers=args.workers, progress=not args.no_progress,
                              dask=args.dask,
                              store_dir=Path(args.store_dir) if args.store_dir else None)
    print(text)
    for w in written:
        print(f"wrote {w}")
    return 0


def _hmap_build(args: argparse.Namespace) -> int:
    from hmapsearch.terrain import require_geo

    require_geo("hmapsearch hmap build")
    from hmapsearch.outputs import check_output_file
    from hmapsearch.terrain.build import build_terrain
    from hmapsearch.terrain.config import load_layers
    from hmapsearch.terrain.io import write_geotiff
    from hmapsearch.terrain.preview import preview

    out = Path(args.out)
    check_output_file(out, "--out")
    tm = build_terrain(load_layers(args.layers))
    write_geotiff(out, tm.hmap.values, tm, ["hospitability"])
    png = preview(tm, out.with_suffix(".png"))
    h = tm.hmap.values
    ny, nx = h.shape
    road = 100 * (tm.factors["roads"] > 0).mean()
    print(f"{args.layers}: {nx} x {ny} cells of {tm.cell:g} m, {road:.1f} % road, "
          f"{100 * (h > 0).mean():.1f} % hospitable, built in {tm.seconds:.2f} s")
    print(f"wrote {out}\nwrote {png}")
    return 0


def _demo_geo(args: argparse.Namespace) -> int:
    from hmapsearch.outputs import check_output_dir
    from hmapsearch.terrain.example import run_example

    check_output_dir(args.out, "--out")
    return run_example(Path(args.out))


def _nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block), exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"hmapsearch: error: {message} (see {self.prog} --help)\n")


def _allow_code_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-code", action="store_true",
                   help="let the scenario import the planner module it names (runs its code; "
                        "HMAPSEARCH_ALLOW_CODE=1 does the same)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="hmapsearch",
        description="Search for a moving target with UAVs on hospitability maps.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("demo", help="run the paper's Fig. 3 and Fig. 4 scenarios, write figures")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.set_defaults(func=_demo)

    p = sub.add_parser("demo-geo", help="the worked example on real OSM roads (geo extra)")
    p.add_argument("--out", default="out/demo-geo", help="output folder (default: out/demo-geo)")
    p.set_defaults(func=_demo_geo)

    p = sub.add_parser("hmap", help="hospitability maps from GIS layers (geo extra)")
    hsub = p.add_subparsers(dest="hmap_command", required=True, parser_class=_Parser)
    q = hsub.add_parser("build", help="build a map from a layers TOML file, write a GeoTIFF")
    q.add_argument("layers", help="layers TOML file")
    q.add_argument("--out", default="hmap.tif", help="output GeoTIFF (a .png preview beside)")
    q.set_defaults(func=_hmap_build)

    p = sub.add_parser("run", help="run one trial of a scenario: figures, JSON record, summary")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--seed", type=_nonneg_int, help="root seed (default: the scenario's)")
    p.add_argument("--out", help="output folder (default: out/<scenario name>)")
    p.add_argument("--variant", help="the variant to run (default: the first)")
    p.add_argument("--planner", help="override the planner by name")
    p.add_argument("--converging", type=_nonneg_int, help="number of converging vehicles")
    p.add_argument("--no-gif", action="store_true", help="skip the animation")
    _allow_code_flag(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("mc", help="Monte Carlo: run every variant N times, summarise")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--trials", type=_nonneg_int, default=50, help="trials per variant (50)")
    p.add_argument("--seed", type=_nonneg_int, help="root seed (default: the scenario's)")
    p.add_argument("--workers", type=_nonneg_int, help="worker processes (default: all cores)")
    p.add_argument("--store", help="SQLite results store: finished trials are kept and skipped")
    p.add_argument("--dask", metavar="ADDRESS|local",
                   help="run on a Dask scheduler, or 'local' for a LocalCluster on loopback")
    p.add_argument("--variant", action="append", help="run only this variant (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", help="export the store's trials to this CSV file")
    p.add_argument("--parquet", help="export the store's trials to this Parquet file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _allow_code_flag(p)
    p.set_defaults(func=_mc)

    p = sub.add_parser("reproduce", help="the paper's Tables I and II beside ours")
    p.add_argument("which", choices=["table1", "table2", "all"])
    p.add_argument("--trials", type=_nonneg_int, default=50, help="trials per row (50)")
    p.add_argument("--workers", type=_nonneg_int, help="worker processes (default: all cores)")
    p.add_argument("--dask", metavar="ADDRESS|local", help="run on a Dask scheduler")
    p.add_argument("--out", default="out/reproduce", help="output folder (out/reproduce)")
    p.add_argument("--store-dir", help="keep each table's trials in DIR/<table>.sqlite, resumable")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_reproduce)
    return parser


@contextlib.contextmanager
def _stop_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`_Terminated` (once), so a run stops as on Ctrl-C."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = [signal.SIGTERM] + ([signal.SIGHUP] if hasattr(signal, "SIGHUP") else [])

    def stop(signum, frame):
        for s in sigs:  # one stop is enough; the cleanup must not be interrupted again
            signal.signal(s, signal.SIG_IGN)
        raise _Terminated(signum)

    old = {s: signal.signal(s, stop) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _error(msg: str) -> int:
    with contextlib.suppress(OSError, ValueError):
        print(f"hmapsearch: error: {msg}", file=sys.stderr)
    return 2


def _os_error(exc: OSError) -> str:
    what = exc.strerror or str(exc) or type(exc).__name__
    return f"{exc.filename}: {what}" if exc.filename else what


def _detach_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the exit flush stays quiet."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)


def main(argv: list[str] | None = None) -> int:
    from hmapsearch import _jitcache
    from hmapsearch.planners.base import consent

    parser = build_parser()
    args = parser.parse_args(argv)
    source = getattr(args, "scenario", None)
    try:
        with (_stop_signals(), warnings.catch_warnings(), _jitcache.guard(),
              consent(getattr(args, "allow_code", False))):
            warnings.simplefilter("default")
            warnings.simplefilter("ignore", PendingDeprecationWarning)  # third-party noise
            code = int(args.func(args) or 0)
            sys.stdout.flush()
            return code
    except HmapsearchError as exc:
        msg = str(exc)
        if source is not None and not msg.startswith((Path(source).name, "-")):
            msg = f"{Path(source).name}: {msg}"  # name the file the bad value came from
        return _error(msg)
    except KeyboardInterrupt as exc:
        how = (f"stopped by {signal.Signals(exc.signum).name}"
               if isinstance(exc, _Terminated) else "interrupted")
        with contextlib.suppress(OSError, ValueError):
            print(f"hmapsearch: {how}; results already written stay on disk (mc with --store: "
                  "the same command resumes)", file=sys.stderr)
        return 128 + exc.signum if isinstance(exc, _Terminated) else 130
    except BrokenPipeError:
        _detach_stdout()
        return _error("the output was closed before all of it was written (broken pipe)")
    except OSError as exc:
        return _error(_os_error(exc))
    except MemoryError as exc:
        return _error(f"out of memory ({exc or 'an allocation failed'}); the limits and how "
                      "to change them: the README's 'Trust and safety'")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
