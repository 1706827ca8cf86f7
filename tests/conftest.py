import pytest
import torch

from neuralcontrol.book.results import COMPARE_ENV, RESULTS_ENV, STRICT_ENV

GATE_ENV = (RESULTS_ENV, COMPARE_ENV, STRICT_ENV)


@pytest.fixture(autouse=True)
def _outside_the_gate(monkeypatch):
    # book/conftest.py sets these for the notebook kernels when the notebooks run in the same pytest session;
    # a unit test starts without them (it sets them itself when it tests the gate).
    for name in GATE_ENV:
        monkeypatch.delenv(name, raising=False)


@pytest.fixture(autouse=True)
def _repeatable():
    # Unit tests compare float64 numbers to tight tolerances; one thread keeps them bitwise repeatable.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    yield
    torch.set_num_threads(threads)
