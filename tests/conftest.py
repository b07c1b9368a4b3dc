import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True)
def _raise_on_float_errors():
    old = np.seterr(all="raise")
    yield
    np.seterr(**old)


@pytest.fixture
def keep_figures(monkeypatch):
    """``keep_figures(module, write=False)``: the figures ``module.save_figure`` would save are
    kept open for inspection (and written when ``write``); all are closed after the test."""
    kept = []

    def patch(module, write: bool = False):
        def keep(fig, path):
            if write:
                fig.savefig(path)
            kept.append(fig)
            return path

        monkeypatch.setattr(module, "save_figure", keep)
        return kept

    yield patch
    import matplotlib.pyplot as plt

    for fig in kept:
        plt.close(fig)


@pytest.fixture
def engines_agree():
    """``engines_agree(setup, n, target_path=False)``: trials ``0 .. n-1`` (root seed 7) give
    the same records and vehicle paths (and target paths) on the compiled and Python loops."""
    from hmapsearch.sim import run_trial, trial_seed

    def check(setup, n: int, target_path: bool = False) -> None:
        for i in range(n):
            a = run_trial(setup, trial_seed(7, i), record=True, engine="compiled")
            b = run_trial(setup, trial_seed(7, i), record=True, engine="python")
            assert a.record() == b.record()
            np.testing.assert_array_equal(a.paths, b.paths)
            if target_path:
                np.testing.assert_array_equal(a.target_path, b.target_path)
            if a.weights is not None or b.weights is not None:  # a mixture's weights
                np.testing.assert_array_equal(a.weights, b.weights)

    return check
