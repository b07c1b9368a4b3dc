"""The ``results``, ``figure`` and ``forecast`` commands of the command line
(:mod:`hmapsearch.cli`)."""

from __future__ import annotations

import argparse

from hmapsearch.cli.args import Parser, allow_code_flag, nonneg_int, positive_int


def _figure_cloud(args: argparse.Namespace) -> int:
    from hmapsearch.runs.cloud_figure import DIFFUSION, PARTICLES, from_command, summary

    print(summary(from_command(args.scenario, args.out, trial=args.trial, seed=args.seed,
                               diffusion=args.diffusion or DIFFUSION,
                               particles=args.particles or PARTICLES,
                               steps=args.steps, binned=args.binned)))
    return 0


def _forecast(args: argparse.Namespace) -> int:
    import json

    from hmapsearch.forecast.report import (
        as_dict,
        check_plot,
        format_table,
        from_command,
        plot_reliability,
    )

    plot = check_plot(args.plot)
    sc, fc = from_command(args.scenario, variant=args.variant, trials=args.trials,
                          steps=args.steps, seed=args.seed,
                          workers=args.workers)
    print(json.dumps(as_dict(sc, fc), indent=1) if args.json else format_table(sc, fc))
    if plot is not None:
        written = plot_reliability(sc, fc, plot)
        if not args.json:
            print(f"wrote {written}")
    return 0


def _results_check(args: argparse.Namespace) -> int:
    from hmapsearch.experiments.results import check_results

    report = check_results(args.folder, sample=args.sample, seed=args.seed)
    for line in report.differences:
        print(line)
    verdict = ("all match" if report.ok
               else f"{len(report.differences)} difference(s): the code no longer gives these "
               "results")
    print(f"{args.folder}: re-ran {report.checked} of {report.total} stored trials (written by "
          f"hmapsearch {report.version or '?'}): {verdict}")
    return 0 if report.ok else 1


def _results_readme(args: argparse.Namespace) -> int:
    from hmapsearch.experiments.results import paste_into_readme

    print(f"wrote {paste_into_readme(args.readme, args.folder, headline=args.headline)}")
    return 0


def add_results_commands(sub) -> None:
    """``results check``, ``results readme``."""
    p = sub.add_parser("results", help="results folders written by reproduce --out")
    rsub = p.add_subparsers(dest="results_command", required=True, parser_class=Parser)
    q = rsub.add_parser("check", help="re-run a random sample of the stored trials; exit 1 "
                        "when any record differs")
    q.add_argument("folder", help="a folder written by reproduce --out")
    q.add_argument("--sample", type=nonneg_int, default=50,
                   help="trials to re-run, across all variants (50)")
    q.add_argument("--seed", type=nonneg_int, default=0, help="seed of the sample (0)")
    q.set_defaults(func=_results_check)
    q = rsub.add_parser("readme", help="paste a results folder's Markdown tables into a README "
                        "between its results markers")
    q.add_argument("readme", help="the README file")
    q.add_argument("folder", help="a folder written by reproduce --out")
    q.add_argument("--headline", action="store_true",
                   help="paste the short headline table (PPP against exhaustive-road, from the "
                   "folder's reproduce.json of reproduce all) between the headline markers")
    q.set_defaults(func=_results_readme)


def add_figure_commands(sub) -> None:
    """``figure cloud``."""
    p = sub.add_parser("figure", help="figures of one trial")
    fsub = p.add_subparsers(dest="figure_command", required=True, parser_class=Parser)
    q = fsub.add_parser("cloud", help="the particle cloud beside the diffusion of one trial")
    q.add_argument("scenario", help="scenario with both variants (particles/table2)")
    q.add_argument("--trial", type=nonneg_int, default=0, help="trial index I (0)")
    q.add_argument("--seed", type=nonneg_int, help="root seed (default: the scenario's)")
    # the defaults are the figure's (hmapsearch.runs.cloud_figure), named here without importing it
    q.add_argument("--diffusion", help="diffusion variant (road/ppp-diffusion/1)")
    q.add_argument("--particles", help="particle variant (road/ppp-ti-particles/1)")
    q.add_argument("--steps", help="comma-separated steps (the reach step, +25, +75, +150)")
    q.add_argument("--binned", action="store_true", help="binned particle density underneath")
    q.add_argument("--out", help="PNG or PDF file (out/<scenario>/cloud-trial<I>.png; "
                   "the seed and the variants named when set)")
    allow_code_flag(q)
    q.set_defaults(func=_figure_cloud)


def add_forecast_command(sub) -> None:
    """``forecast``."""
    p = sub.add_parser("forecast", help="score a variant's target density against the true "
                       "target: coverage, log score, sharpness, without and with looks")
    p.add_argument("scenario", help="scenario TOML file, or a shipped name (particles/table2)")
    p.add_argument("--variant", help="the variant to score (default: the first)")
    p.add_argument("--trials", type=positive_int, default=200,
                   help="trials 0 .. N-1, each meeting the target it meets in mc (200)")
    # the default is the report's (hmapsearch.forecast.report), named without importing it
    p.add_argument("--steps", help="comma-separated steps since the sighting "
                   "(25,50,100,200), of those by default the ones the trials reach (their "
                   "last step when none is)")
    p.add_argument("--seed", type=nonneg_int, help="root seed (default: the scenario's)")
    p.add_argument("--workers", type=nonneg_int, help="worker processes (default: all cores; "
                   "the same scores on any number)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", help="reliability plot, a PNG or PDF file")
    allow_code_flag(p)
    p.set_defaults(func=_forecast)
