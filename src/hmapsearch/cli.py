"""The command line: ``hmapsearch demo | run | mc | reproduce | results``. No logic of its own."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from hmapsearch.errors import HmapsearchError


def _demo(args: argparse.Namespace) -> int:
    from hmapsearch import demo

    return demo.run_demo(Path(args.out))


def _run(args: argparse.Namespace) -> int:
    from hmapsearch.runner import prepare, run_one, summary

    sc = prepare(args.scenario, variant=args.variant, planner=args.planner,
                 converging=args.converging, seed=args.seed)
    out = Path(args.out) if args.out else Path("out") / sc.name
    setup, result, written = run_one(sc, out, gif=not args.no_gif, index=args.trial)
    print(summary(sc, setup, result, index=args.trial))
    for w in written:
        print(f"wrote {w}")
    return 0


def _mc(args: argparse.Namespace) -> int:
    import json

    from hmapsearch.experiment import format_table, run_experiment
    from hmapsearch.scenario import load_scenario

    sc = load_scenario(args.scenario)
    if args.seed is not None:
        sc = sc.override({"run.seed": args.seed})
    res = run_experiment(sc, trials=args.trials, variants=args.variant, workers=args.workers,
                         store=args.store, dask=args.dask, progress=not args.no_progress)
    if args.json:
        data = {"scenario": sc.name, "variants": [v.as_dict() for v in res.variants],
                "comparisons": [c.as_dict() for c in res.comparisons]}
        print(json.dumps(data, indent=1))
    else:
        print(format_table(res))
        print(f"{res.ran} trial(s) run, {res.skipped} taken from the store, "
              f"{res.wall_s:.1f} s wall")
    if args.csv or args.parquet:
        _export(args.store, sc, args.csv, args.parquet, args.trials)
    return 0


def _export(store, sc, csv_path, parquet_path, trials) -> None:
    from hmapsearch.errors import HmapsearchError
    from hmapsearch.experiment import store_digest
    from hmapsearch.store import Store, export_csv, export_parquet

    if store is None:
        raise HmapsearchError("--csv and --parquet export a --store: give one")
    db = Store(store, store_digest(sc), sc.name)
    try:
        if csv_path:
            print(f"wrote {export_csv(db.rows(trials=trials), csv_path)}")
        if parquet_path:
            print(f"wrote {export_parquet(db.rows(trials=trials), parquet_path)}")
    finally:
        db.close()


def _reproduce(args: argparse.Namespace) -> int:
    from hmapsearch.reproduce import reproduce

    text, written = reproduce(args.which, trials=args.trials, out=Path(args.out),
                              workers=args.workers, progress=not args.no_progress,
                              dask=args.dask,
                              store_dir=Path(args.store_dir) if args.store_dir else None)
    print(text)
    for w in written:
        print(f"wrote {w}")
    return 0


def _results_check(args: argparse.Namespace) -> int:
    from hmapsearch.results import check_results

    report = check_results(args.folder, sample=args.sample, seed=args.seed)
    for line in report.differences:
        print(line)
    verdict = ("all match" if report.ok
               else f"{len(report.differences)} difference(s): the code no longer gives these "
               "results")
    print(f"{args.folder}: re-ran {report.checked} of {report.total} stored trials (written by "
          f"hmapsearch {report.version or '?'}): {verdict}")
    return 0 if report.ok else 1


def _hmap_build(args: argparse.Namespace) -> int:
    from hmapsearch.terrain import require_geo

    require_geo("hmapsearch hmap build")
    from hmapsearch.terrain.build import build_terrain
    from hmapsearch.terrain.config import load_layers
    from hmapsearch.terrain.io import write_geotiff
    from hmapsearch.terrain.preview import preview

    tm = build_terrain(load_layers(args.layers))
    out = Path(args.out)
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
    from hmapsearch.demo_geo import run_example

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
    p.add_argument("--trial", type=_nonneg_int, default=0,
                   help="replay trial I of a Monte Carlo run (its seed: trial_seed(seed, I))")
    p.add_argument("--no-gif", action="store_true", help="skip the animation")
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
    p.set_defaults(func=_mc)

    p = sub.add_parser("reproduce", help="the paper's Tables I and II beside ours")
    p.add_argument("which", choices=["table1", "table2", "all"])
    p.add_argument("--trials", type=_nonneg_int, default=50, help="trials per row (50)")
    p.add_argument("--workers", type=_nonneg_int, help="worker processes (default: all cores)")
    p.add_argument("--dask", metavar="ADDRESS|local", help="run on a Dask scheduler")
    p.add_argument("--out", default="out/reproduce",
                   help="output folder (out/reproduce): records, summaries, tables, chart")
    p.add_argument("--store-dir", help="keep each table's trials in DIR/<table>.sqlite, resumable")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("results", help="results folders written by reproduce --out")
    rsub = p.add_subparsers(dest="results_command", required=True, parser_class=_Parser)
    q = rsub.add_parser("check", help="re-run a random sample of the stored trials; exit 1 "
                        "when any record differs")
    q.add_argument("folder", help="a folder written by reproduce --out")
    q.add_argument("--sample", type=_nonneg_int, default=50,
                   help="trials to re-run, across all variants (50)")
    q.add_argument("--seed", type=_nonneg_int, default=0, help="seed of the sample (0)")
    q.set_defaults(func=_results_check)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.simplefilter("ignore", PendingDeprecationWarning)  # third-party noise
            return int(args.func(args) or 0)
    except HmapsearchError as exc:
        msg = str(exc)
        source = getattr(args, "scenario", None)
        if source is not None and not msg.startswith(Path(source).name):
            msg = f"{Path(source).name}: {msg}"  # name the file the bad value came from
        print(f"hmapsearch: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hmapsearch: interrupted; results already written stay on disk (mc with --store: "
              "the same command resumes)", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
