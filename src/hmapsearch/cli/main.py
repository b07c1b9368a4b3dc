"""The command line: ``hmapsearch demo | run | mc | reproduce | results | plan | scenarios |
figure | ...``. No logic of its own.

Whatever goes wrong, the user gets one ``hmapsearch: error: ...`` line and exit code 2: bad
input, an OS error (a full disk, a file-size limit, a read-only folder, a closed pipe), a
damaged Numba cache. SIGTERM and SIGHUP stop a run as Ctrl-C does. Output options are checked
before any trial runs.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from pathlib import Path

from hmapsearch.cli.args import Parser, allow_code_flag, empty_path_option, nonneg_int
from hmapsearch.cli.results import add_figure_commands, add_forecast_command, add_results_commands
from hmapsearch.cli.stops import interrupted, resume_hint, stop_exception, stop_signals
from hmapsearch.errors import HmapsearchError


def _demo(args: argparse.Namespace) -> int:
    from hmapsearch.common.outputs import check_output_dir
    from hmapsearch.runs import demo

    check_output_dir(args.out, "--out")
    return demo.run_demo(Path(args.out))


def _run(args: argparse.Namespace) -> int:
    from hmapsearch.common.names import default_out
    from hmapsearch.common.outputs import check_output_dir
    from hmapsearch.config.catalog import resolve
    from hmapsearch.runs.runner import overrides_name, prepare, run_one, summary

    sc = prepare(resolve(args.scenario), variant=args.variant, planner=args.planner,
                 converging=args.converging, seed=args.seed)
    out = Path(args.out) if args.out else default_out(sc.name, sc.variant_name,
                                                      overrides_name(args.planner, args.converging,
                                                                     args.seed, args.trial))
    check_output_dir(out, "--out")
    setup, result, written = run_one(sc, out, gif=not args.no_gif, index=args.trial)
    print(summary(sc, setup, result, index=args.trial))
    for w in written:
        print(f"wrote {w}")
    return 0


def _mc(args: argparse.Namespace) -> int:
    import json

    from hmapsearch.config.catalog import resolve
    from hmapsearch.config.scenario import load_scenario
    from hmapsearch.experiments.experiment import format_table, run_experiment

    _check_mc_outputs(args)
    sc = load_scenario(resolve(args.scenario))
    if args.seed is not None:
        sc = sc.override({"run.seed": args.seed})
    res = run_experiment(sc, trials=args.trials, variants=args.variant, workers=args.workers,
                         store=args.store, dask=args.dask, progress=not args.no_progress)
    if args.json:
        data = {"scenario": sc.name, "variants": [v.as_dict() for v in res.variants],
                "comparisons": [c.as_dict() for c in res.comparisons], "notes": res.notes}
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
    from hmapsearch.common.outputs import check_output_file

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
    from hmapsearch.experiments.experiment import store_digest
    from hmapsearch.experiments.store import Store, export_csv, export_parquet

    db = Store(store, store_digest(sc), sc.name)
    try:
        if csv_path:
            print(f"wrote {export_csv(db.rows(trials=trials), csv_path)}")
        if parquet_path:
            print(f"wrote {export_parquet(db.rows(trials=trials), parquet_path)}")
    finally:
        db.close()


def _reproduce(args: argparse.Namespace) -> int:
    from hmapsearch.common.outputs import check_output_dir
    from hmapsearch.experiments.reproduce import reproduce
    from hmapsearch.experiments.results import check_out_block

    check_output_dir(args.out, "--out")
    check_out_block(args.out, args.which if args.which in ("particles", "comms", "mixture",
                                                           "forecast", "scale")
                    else "",
                    f"reproduce {args.which}")
    if args.which == "forecast":
        from hmapsearch.common.guards import cores
        from hmapsearch.forecast.study import REPORT_SEED, reproduce_forecast

        seed = REPORT_SEED if args.seed is None else args.seed
        text, written = reproduce_forecast(trials=args.trials, out=Path(args.out), seed=seed,
                                           workers=cores(args.workers))
        print(text)
        for w in written:
            print(f"wrote {w}")
        return 0
    if args.store_dir:
        check_output_dir(args.store_dir, "--store-dir")
    text, written = reproduce(args.which, trials=args.trials, out=Path(args.out),
                              workers=args.workers, progress=not args.no_progress,
                              dask=args.dask,
                              store_dir=Path(args.store_dir) if args.store_dir else None,
                              only=args.only)
    print(text)
    for w in written:
        print(f"wrote {w}")
    return 0


def _hmap_build(args: argparse.Namespace) -> int:
    from hmapsearch.terrain import require_geo

    require_geo("hmapsearch hmap build")
    from hmapsearch.common.outputs import check_output_file
    from hmapsearch.terrain.build import build_terrain
    from hmapsearch.terrain.config import load_layers
    from hmapsearch.terrain.preview import preview_path, write_map

    out = Path(args.out)
    check_output_file(out, "--out")
    preview_path(out, "--out")  # another file than the map, before the work
    tm = build_terrain(load_layers(args.layers))
    out, png = write_map(tm, out)
    h = tm.hmap.values
    ny, nx = h.shape
    road = 100 * (tm.factors["roads"] > 0).mean()
    print(f"{args.layers}: {nx} x {ny} cells of {tm.cell:g} m, {road:.1f} % road, "
          f"{100 * (h > 0).mean():.1f} % hospitable, built in {tm.seconds:.2f} s")
    print(f"wrote {out}\nwrote {png}")
    return 0


def _demo_geo(args: argparse.Namespace) -> int:
    from hmapsearch.common.outputs import check_output_dir
    from hmapsearch.runs.demo_geo import run_example

    check_output_dir(args.out, "--out")
    return run_example(Path(args.out))


def _plan(args: argparse.Namespace) -> int:
    from hmapsearch.common.names import default_out
    from hmapsearch.common.outputs import check_output_dir
    from hmapsearch.config.catalog import resolve
    from hmapsearch.field.mission import load_mission
    from hmapsearch.field.outputs import write_outputs
    from hmapsearch.field.plan import plan_mission, summary
    from hmapsearch.terrain import require_geo

    require_geo("hmapsearch plan")  # before any work: the map and the outputs need it
    if args.mission and args.mission_opt:
        raise HmapsearchError("plan: give the mission once (MISSION or --mission MISSION)")
    if args.out:
        check_output_dir(args.out, "--out")
    n_check, check_seed = _check_args(args)
    given = args.mission or args.mission_opt
    mission = load_mission(resolve(given, what="mission")) if given else None
    if args.from_dir is not None:
        from hmapsearch.field.replan import replan

        if args.flown is None or args.not_found_at is None:
            raise HmapsearchError("--from needs --flown TRACKS.geojson and --not-found-at TIME")
        plan = replan(args.from_dir, args.flown, args.not_found_at, mission)
    else:
        if mission is None:
            raise HmapsearchError("plan: give a MISSION file (or --from a previous plan's "
                                  "output folder)")
        if args.flown is not None or args.not_found_at is not None:
            raise HmapsearchError("--flown and --not-found-at go with --from PREVIOUS_OUTPUT")
        from hmapsearch.field.segments import check_segments

        check_segments(mission)  # before the plan's work
        plan = plan_mission(mission)
    out = Path(args.out) if args.out else default_out(f"plan-{plan.mission.name}")
    check_output_dir(out, "--out")
    print(summary(plan))
    for w in write_outputs(plan, out, replanned_from=args.from_dir):
        print(f"wrote {w}")
    from hmapsearch.field.outputs import budget_text

    print("\n".join(x for x in budget_text(plan, out).splitlines() if x.startswith("plan check")))
    if n_check is not None:
        from hmapsearch.field.check import check, check_table

        print(check_table(check(plan, n_check, check_seed), plan.timing.step_s))
    return 0


def _check_args(args: argparse.Namespace) -> tuple[int | None, int]:
    """``--check N`` and ``--check-seed S`` of ``plan``, validated before any work."""
    from hmapsearch.field.check import check_count

    if args.check is None:
        return None, 0
    from hmapsearch.common.validate import whole_number

    seed = whole_number(args.check_seed)
    if seed is None:
        raise HmapsearchError(f"--check-seed must be a whole number >= 0, got "
                              f"{args.check_seed!r}")
    return check_count(args.check), seed


def _check_plan(args: argparse.Namespace) -> int:
    from hmapsearch.export.plancheck import run_check

    return run_check(args.files)


def _demo_field(args: argparse.Namespace) -> int:
    from hmapsearch.common.outputs import check_output_dir
    from hmapsearch.field.example import run_example

    check_output_dir(args.out, "--out")
    return run_example(Path(args.out))


def _scenarios_list(args: argparse.Namespace) -> int:
    from hmapsearch.config.catalog import entries

    es = entries()
    width = max(len(e.name) for e in es)
    for e in es:
        print(f"{e.name:<{width}}  {e.kind:<8}  {e.description}")
    return 0


def _scenarios_variants(args: argparse.Namespace) -> int:
    from hmapsearch.config.catalog import is_mission, resolve
    from hmapsearch.config.scenario import load_scenario

    path = resolve(args.name)
    if is_mission(path):
        raise HmapsearchError(f"{args.name}: a field mission, not a scenario; a mission has no "
                              f"variants (plan it: hmapsearch plan {args.name})")
    sc = load_scenario(path)
    if not sc.variants:
        print(f"{sc.name}: no variants (runs as it is)")
        return 0
    width = max(len(v.name) for v in sc.variants)
    for v in sc.variants:
        run = sc.apply_variant(v)  # the planner and count it runs, its own or the scenario's
        keys = ", ".join(k for k, _ in v.set)
        print(f"{v.name:<{width}}  {run.planner.name}, {run.vehicles.converging} converging"
              + (f"; sets {keys}" if keys else ""))
    return 0


def _scenarios_copy(args: argparse.Namespace) -> int:
    from hmapsearch.config.catalog import copy

    for w in copy(args.name, args.dest, force=args.force):
        print(f"wrote {w}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from hmapsearch import __version__

    parser = Parser(
        prog="hmapsearch",
        description="Search for a moving target with UAVs on hospitability maps.",
    )
    parser.add_argument("--version", action="version", version=f"hmapsearch {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    _demo_and_field_commands(sub)
    _search_commands(sub)
    add_results_commands(sub)
    add_figure_commands(sub)
    add_forecast_command(sub)
    return parser


def _demo_and_field_commands(sub) -> None:
    """``demo``, ``demo-geo``, ``hmap build``, ``demo-field``, ``plan``, ``scenarios``."""
    p = sub.add_parser("demo", help="run the paper's Fig. 3 and Fig. 4 scenarios, write figures")
    p.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    p.set_defaults(func=_demo)

    p = sub.add_parser("demo-geo", help="the worked example on real OSM roads (geo extra)")
    p.add_argument("--out", default="out/demo-geo", help="output folder (default: out/demo-geo)")
    p.set_defaults(func=_demo_geo)

    p = sub.add_parser("hmap", help="hospitability maps from GIS layers (geo extra)")
    hsub = p.add_subparsers(dest="hmap_command", required=True, parser_class=Parser)
    q = hsub.add_parser("build", help="build a map from a layers TOML file, write a GeoTIFF")
    q.add_argument("layers", help="layers TOML file")
    q.add_argument("--out", default="hmap.tif", help="output GeoTIFF (a .png preview beside)")
    q.set_defaults(func=_hmap_build)

    p = sub.add_parser("demo-field", help="the worked field plan on real OSM roads: 1-3 UAVs, "
                       "ground-station files, re-plan (geo and field extras)")
    p.add_argument("--out", default="out/demo-field",
                   help="output folder (default: out/demo-field)")
    p.set_defaults(func=_demo_field)

    p = sub.add_parser("plan", help="plan a sortie from a mission in physical units: waypoints "
                       "(GeoJSON, KML, QGroundControl .plan), success over time, density")
    p.add_argument("mission", nargs="?", help="mission TOML file (or a shipped name); with "
                   "--from, default the previous plan's mission")
    p.add_argument("--mission", dest="mission_opt", metavar="MISSION",
                   help="the mission file, as MISSION (with --from: one that names the "
                   "mission's files where they are now)")
    p.add_argument("--out", help="output folder (default: out/plan-<mission name>)")
    p.add_argument("--from", dest="from_dir", metavar="PREVIOUS",
                   help="re-plan: a previous plan's output folder")
    p.add_argument("--flown", metavar="TRACKS", help="with --from: GeoJSON of the tracks "
                   "flown since, a time per vertex")
    p.add_argument("--not-found-at", metavar="TIME", help="with --from: the target was still "
                   "not found at this ISO 8601 time (or 'now'); the next sortie launches then")
    p.add_argument("--check", metavar="N", help="simulate N targets of the mission's motion "
                   "model under the plan: predicted against simulated success per quarter")
    p.add_argument("--check-seed", metavar="S", default="1",
                   help="the seed of --check's targets (default 1)")
    allow_code_flag(p)
    p.set_defaults(func=_plan)

    p = sub.add_parser("check-plan", help="check QGroundControl .plan files against QGC's plan "
                       "schema and the MAVLink command table (exit 1 when one fails)")
    p.add_argument("files", nargs="+", metavar="FILE_OR_FOLDER",
                   help=".plan files, or folders whose .plan files to check")
    p.set_defaults(func=_check_plan)

    p = sub.add_parser("scenarios", help="the shipped scenarios and missions, by name")
    ssub = p.add_subparsers(dest="scenarios_command", required=True, parser_class=Parser)
    q = ssub.add_parser("list", help="list them")
    q.set_defaults(func=_scenarios_list)
    q = ssub.add_parser("variants", help="the variants of one (the names --variant takes)")
    q.add_argument("name", help="a shipped name (e.g. mixture/tuning) or a scenario file")
    q.set_defaults(func=_scenarios_variants)
    q = ssub.add_parser("copy", help="copy one (and the files it names) into a folder")
    q.add_argument("name", help="e.g. paper/table1")
    q.add_argument("dest", help="folder")
    q.add_argument("--force", action="store_true", help="overwrite files there")
    q.set_defaults(func=_scenarios_copy)


def _search_commands(sub) -> None:
    """``run``, ``mc``, ``reproduce``."""
    p = sub.add_parser("run", help="run one trial of a scenario: figures, JSON record, summary")
    p.add_argument("scenario", help="scenario TOML file, or a shipped name (paper/fig4)")
    p.add_argument("--seed", type=nonneg_int, help="root seed (default: the scenario's)")
    p.add_argument("--out", help="output folder (default: out/<scenario name>[/<variant>]"
                   "[/<what --planner, --converging, --seed, --trial set>])")
    p.add_argument("--variant", help="the variant to run (default: the first)")
    p.add_argument("--planner", help="override the planner by name")
    p.add_argument("--converging", type=nonneg_int, help="number of converging vehicles")
    p.add_argument("--trial", type=nonneg_int, default=0,
                   help="replay trial I of a Monte Carlo run (its seed: trial_seed(seed, I))")
    p.add_argument("--no-gif", action="store_true", help="skip the animation")
    allow_code_flag(p)
    p.set_defaults(func=_run)

    p = sub.add_parser("mc", help="Monte Carlo: run every variant N times, summarise")
    p.add_argument("scenario", help="scenario TOML file, or a shipped name (paper/table1)")
    p.add_argument("--trials", type=nonneg_int, default=50, help="trials per variant (50)")
    p.add_argument("--seed", type=nonneg_int, help="root seed (default: the scenario's)")
    p.add_argument("--workers", type=nonneg_int, help="worker processes (default: all cores)")
    p.add_argument("--store", help="SQLite results store: finished trials are kept and skipped")
    p.add_argument("--dask", metavar="ADDRESS|local",
                   help="run on a Dask scheduler, or 'local' for a LocalCluster on loopback")
    p.add_argument("--variant", action="append", help="run only this variant (repeatable)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", help="export the store's trials to this CSV file")
    p.add_argument("--parquet", help="export the store's trials to this Parquet file")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    allow_code_flag(p)
    p.set_defaults(func=_mc)

    p = sub.add_parser("reproduce", help="the paper's Tables I and II beside ours; "
                       "'particles': the particle density against the diffusion; "
                       "'comms': PPP over a limited channel; 'mixture': the mixture against "
                       "the particles; 'forecast': the forecast scores of the mixture, the "
                       "particles and the diffusion; 'scale': 1-64 UAVs on growing maps")
    p.add_argument("which", choices=["table1", "table2", "all", "particles", "comms",
                                     "mixture", "forecast", "scale"])
    p.add_argument("--trials", type=nonneg_int, default=50, help="trials per row (50)")
    p.add_argument("--seed", type=nonneg_int, help="forecast: the report seed (5119, never "
                   "tuned on)")
    p.add_argument("--workers", type=nonneg_int, help="worker processes (default: all cores)")
    p.add_argument("--dask", metavar="ADDRESS|local", help="run on a Dask scheduler")
    p.add_argument("--out", default="out/reproduce",
                   help="output folder (out/reproduce): records, summaries, tables, chart")
    p.add_argument("--store-dir", help="keep each table's trials in DIR/<table>.sqlite, resumable")
    p.add_argument("--only", action="append", metavar="STUDY",
                   help="comms: run only this study (repeatable, e.g. comms/table1); the others "
                   "are read back from --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_reproduce)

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
    if sys.stdout is None:  # started with stdout closed (>&-): what it prints would be lost
        return _error("standard output is closed: redirect it to a file or to /dev/null")
    try:  # Ctrl-C while the modules load is an interrupt like any other
        from hmapsearch.common import jitcache
        from hmapsearch.common.consent import consent

        parser = build_parser()
        args = parser.parse_args(argv)
    except KeyboardInterrupt as exc:
        return interrupted(exc)
    source = (getattr(args, "scenario", None) or getattr(args, "mission", None)
              or getattr(args, "mission_opt", None))
    if (empty := empty_path_option(args)) is not None:
        return _error(f"{empty[0]} {empty[1]!r}: name a file or folder to write")
    resume_hint(getattr(args, "command", None), args)
    pending: list[int] = []  # a stop signal received (its exception may have been lost)
    try:
        with (stop_signals(pending), warnings.catch_warnings(), jitcache.announcing(),
              jitcache.guard(), consent(getattr(args, "allow_code", False))):
            warnings.simplefilter("default")
            warnings.simplefilter("ignore", PendingDeprecationWarning)  # third-party noise
            code = int(args.func(args) or 0)
            sys.stdout.flush()
            return interrupted(stop_exception(pending[0])) if pending else code
    except KeyboardInterrupt as exc:
        return interrupted(exc)
    except (HmapsearchError, OSError, MemoryError) as exc:
        if pending:  # what a lost stop left behind (a half-compiled kernel, say)
            return interrupted(stop_exception(pending[0]))
        return _failure(exc, source)


def _failure(exc: Exception, source: str | None) -> int:
    """The one-line error of a command that failed."""
    if isinstance(exc, BrokenPipeError):
        _detach_stdout()
        return _error("the output was closed before all of it was written (broken pipe)")
    if isinstance(exc, OSError):
        return _error(_os_error(exc))
    if isinstance(exc, MemoryError):
        return _error(f"out of memory ({exc or 'an allocation failed'}); the limits and how "
                      "to change them: the README's 'Trust and safety'")
    msg = str(exc)
    if source is not None and not msg.startswith((Path(source).name, "-")):
        msg = f"{Path(source).name}: {msg}"  # name the file the bad value came from
    return _error(msg)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
