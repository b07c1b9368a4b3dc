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
