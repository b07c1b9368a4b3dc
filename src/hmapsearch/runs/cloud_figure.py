"""``hmapsearch figure cloud``: one trial under the paper's diffusion and under the particle
density, side by side at a few steps (:func:`hmapsearch.viz.plot_cloud.fig_cloud`).

Both variants run trial ``i`` with the same seed, :func:`hmapsearch.sim.trial_seed`, so they
meet the same target: it moves on its own stream. The vehicles differ as soon as the two
densities lead their planners apart.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hmapsearch.config.assemble import build_setup
from hmapsearch.config.scenario import Scenario
from hmapsearch.errors import HmapsearchError
from hmapsearch.runs.runner import looked_cells
from hmapsearch.sim import TrialResult, TrialSetup, trial_seed
from hmapsearch.sim.engine import Trial
from hmapsearch.viz.plot_cloud import CloudPanel, CloudRow, fig_cloud

#: The variants drawn by default (those of ``scenarios/particles/table1`` and ``table2``).
DIFFUSION = "road/ppp-diffusion/1"
PARTICLES = "road/ppp-ti-particles/1"
#: The default steps: the reach step (the first at which a converging vehicle could cover the
#: last sighting) and these many steps after it.
AFTER_REACH = (0, 25, 75, 150)
#: The file types the figure is written as (by the name's suffix).
FORMATS = (".png", ".pdf")


@dataclass(frozen=True, kw_only=True, slots=True)
class CloudFigure:
    """What :func:`cloud_figure` drew: the file, the steps, and each variant's whole trial
    (run on to its end after the last panel)."""

    path: Path
    steps: tuple[int, ...]
    results: dict[str, TrialResult]


#: The most columns a cloud figure draws.
MAX_STEPS = 12


def parse_steps(text: str) -> tuple[int, ...]:
    """``"26,50,100"`` as steps: positive integers, sorted, each once, at most
    :data:`MAX_STEPS` (a column each).

    Raises:
        HmapsearchError: naming ``--steps`` and the value.
    """
    from hmapsearch.common.validate import whole_number

    parsed = [whole_number(s) for s in text.split(",")]
    steps = [] if None in parsed else parsed
    if not steps or min(steps) < 1:
        raise HmapsearchError(f"--steps: expected positive integers separated by commas "
                              f"(e.g. 26,50,100), got {text!r}")
    if len(set(steps)) > MAX_STEPS:
        raise HmapsearchError(f"--steps: at most {MAX_STEPS} steps (a column each), got "
                              f"{len(set(steps))}")
    return tuple(sorted(set(steps)))


def default_steps(setup: TrialSetup) -> tuple[int, ...]:
    """The reach step and :data:`AFTER_REACH` steps after it, clipped to the trial's last."""
    last = setup.cap - 1
    return tuple(sorted({min(max(setup.k0, 1) + d, last) for d in AFTER_REACH}))


#: The density models of the second row: a particle cloud, or a mixture (drawn binned, with
#: its component weights).
CLOUD_MODELS = ("particles", "mixture")


def _variant(sc: Scenario, name: str, flag: str, particles: bool) -> Scenario:
    """Variant ``name`` of ``sc``, which must use the particle density (or a mixture) or a
    diffusion."""
    kind = "a particle or mixture" if particles else "a diffusion"
    fits = [v for v in sc.variants
            if (sc.apply_variant(v).density.model in CLOUD_MODELS) == particles]
    known = ", ".join(repr(v.name) for v in fits) or "none"
    v = next((v for v in sc.variants if v.name == name), None)
    if v is None:
        raise HmapsearchError(f"{flag}: unknown variant {name!r}; {kind} density in "
                              f"{sc.name}: {known}")
    out = sc.apply_variant(v)
    if (out.density.model in CLOUD_MODELS) != particles:
        raise HmapsearchError(f"{flag}: variant {name!r} has density.model "
                              f"{out.density.model!r}; name one with {kind} density: {known}")
    return out


def resolve_pair(sc: Scenario, diffusion: str, particles: str) -> tuple[Scenario, Scenario]:
    """The two variants to draw, checked: a diffusion, a particle density, one trial.

    Raises:
        HmapsearchError: an unknown variant, one of the wrong density model, or two variants
            that do not meet the same target on the same map.
    """
    if not sc.variants:
        raise HmapsearchError("the scenario has no variants; the figure draws a "
                              "diffusion variant and a particle variant of one scenario")
    a = _variant(sc, diffusion, "--diffusion", False)
    b = _variant(sc, particles, "--particles", True)
    for section in ("map", "target"):
        if getattr(a, section) != getattr(b, section):
            raise HmapsearchError(f"--particles: variant {particles!r} has other {section} "
                                  f"settings than {diffusion!r}; the two rows must show the "
                                  "same trial")
    return a, b


def trial_panels(setup: TrialSetup, seed, steps: Sequence[int]
                 ) -> tuple[tuple[CloudPanel, ...], TrialResult]:
    """Run one trial and take its state at ``steps`` (sorted); once the trial has ended, each
    later panel shows its last state. Returns the panels and the trial's result, run on to
    its end."""
    t = Trial(setup, seed)
    paths, tpath = [t.positions.copy()], [t.target.copy()]
    out = []
    for step in steps:
        while not t.done and t.k < step:
            before = t.k
            t.run_until(before + 1)
            if t.k > before:  # a step that ends the trial leaves the state where it was
                paths.append(t.positions.copy())
                tpath.append(t.target.copy())
        k_det = t.result().k_detect
        pa = np.array(paths)
        w = t.weights  # a mixture: drawn binned, its weights in the title
        out.append(CloudPanel(step=step, shown=t.k, density=t.density.copy(),
                              particles=t.particles if w is None else None,
                              weights=None if w is None else tuple(zip(
                                  setup.model.labels(), (float(v) for v in w), strict=True)),
                              paths=pa, target_path=np.array(tpath),
                              looked=looked_cells(setup, pa, t.k),
                              found_at=k_det if k_det is not None and k_det <= t.k else None))
    return tuple(out), t.run()


def cloud_figure(sc: Scenario, out: str | Path, *, trial: int = 0, diffusion: str = DIFFUSION,
                 particles: str = PARTICLES, steps: Sequence[int] | None = None,
                 binned: bool = False) -> CloudFigure:
    """Draw trial ``trial`` of ``sc`` under variants ``diffusion`` and ``particles``.

    Args:
        sc: The scenario, with its variants.
        out: The figure's file.
        trial: The trial's index (its seed: ``trial_seed(run.seed, trial)``).
        steps: The columns' steps (default: :func:`default_steps`).
        binned: Draw the particles' binned density faint under the cloud.

    Raises:
        HmapsearchError: bad variants (:func:`resolve_pair`), a negative trial, or a step past
            the trial's last.
    """
    if trial < 0:
        raise HmapsearchError(f"--trial: expected an integer >= 0, got {trial!r}")
    a, b = resolve_pair(sc, diffusion, particles)
    setups = [build_setup(a), build_setup(b)]
    last = min(s.cap for s in setups) - 1
    steps = default_steps(setups[0]) if steps is None else tuple(sorted(set(steps)))
    bad = [s for s in steps if not 1 <= s <= last]
    if bad:
        raise HmapsearchError(f"--steps: step {bad[0]} is outside the trial's steps 1 .. {last}")
    rows, results = [], {}
    for name, sc_v, setup in ((diffusion, a, setups[0]), (particles, b, setups[1])):
        panels, results[name] = trial_panels(setup, trial_seed(sc.run.seed, trial), steps)
        what = (f"particles, N = {sc_v.density.particles}" if sc_v.density.model == "particles"
                else f"mixture of {len(sc_v.density.component_configs())}"
                if sc_v.density.model == "mixture" else f"diffusion ({sc_v.density.hmap_mode})")
        rows.append(CloudRow(label=f"{name}\n{what}", panels=panels, modes=tuple(setup.modes)))
    title = (f"{sc.name}, trial {trial} (seed {sc.run.seed}): the same target under both "
             "density models")
    s0 = setups[0]
    path = fig_cloud(s0.hmap_obj, rows, out, last_known=s0.last_known, title=title,
                     binned=binned)
    return CloudFigure(path=Path(path), steps=steps, results=results)


def default_name(trial: int = 0, seed: int | None = None, diffusion: str = DIFFUSION,
                 particles: str = PARTICLES) -> str:
    """The figure's default file name: ``cloud-trial<I>.png``, with the seed and the two
    variants when the command line sets them (``cloud-trial0_seed-5_heading_ppp-ti-
    particles_1_vs_heading_ppp-diffusion_1.png``), so that another figure does not write over
    it."""
    from hmapsearch.common.names import file_name

    parts = [f"cloud-trial{trial}"]
    if seed is not None:
        parts.append(f"seed-{seed}")
    if (diffusion, particles) != (DIFFUSION, PARTICLES):
        parts.append(f"{file_name(particles)}_vs_{file_name(diffusion)}")
    return "_".join(parts) + ".png"


def from_command(scenario: str | Path, out: str | Path | None, *, trial: int = 0,
                 seed: int | None = None, diffusion: str = DIFFUSION,
                 particles: str = PARTICLES, steps: str | None = None,
                 binned: bool = False) -> CloudFigure:
    """``hmapsearch figure cloud``: the scenario by file or shipped name, the steps as text,
    the output file (default ``out/<scenario>/``:func:`default_name`) checked before any
    trial runs (a ``.png`` or ``.pdf`` file)."""
    from hmapsearch.common.names import default_out
    from hmapsearch.common.outputs import check_output_file
    from hmapsearch.config.catalog import resolve
    from hmapsearch.config.scenario import load_scenario

    parsed = parse_steps(steps) if steps is not None else None
    sc = load_scenario(resolve(scenario))
    if seed is not None:
        sc = sc.override({"run.seed": seed})
    path = Path(out) if out else default_out(sc.name) / default_name(trial, seed, diffusion,
                                                                      particles)
    if path.suffix.lower() not in FORMATS:
        raise HmapsearchError(f"--out {str(path)!r}: the figure is written as "
                              f"{' or '.join(f[1:].upper() for f in FORMATS)}; name a file "
                              f"ending in {' or '.join(FORMATS)}")
    check_output_file(path, "--out")
    return cloud_figure(sc, path, trial=trial, diffusion=diffusion, particles=particles,
                        steps=parsed, binned=binned)


def summary(fig: CloudFigure) -> str:
    """Each variant's trial in a line, then the file written."""
    lines = [f"{name}: " + (f"found at step {r.k_detect}" if r.found
                            else f"not found in {r.steps} steps")
             for name, r in fig.results.items()]
    return "\n".join([*lines, f"steps drawn: {', '.join(map(str, fig.steps))}",
                      f"wrote {fig.path}"])
