"""The book's single-sourcing recipe (paper §2.3.1) on other instances: any lead time and demand, the network's
unit of stock chosen from them, and the exact evaluator's early refusal of a policy that drifts away."""

import math
import os
import time

import pytest
import torch
from torch import nn

import neuralcontrol as nc
from neuralcontrol.book.sections import inventory as inv
from neuralcontrol.controllers import NNC, FloorPositivePart, InitialInventory, InventoryNNC
from neuralcontrol.dynamics import DiscreteDemand, SingleSourcing

# A skewed demand on 0..6, most of its mass on small values (mean 1.7), with lead time 3: a reader's instance.
SKEWED = DiscreteDemand(tuple(range(7)), (0.30, 0.25, 0.17, 0.12, 0.08, 0.05, 0.03))


def constant_order(q):
    return lambda k, x: x[:, :1] * 0 + q  # ignores the inventory


def test_a_setup_with_lead_time_3_and_a_skewed_demand_builds_that_instance():
    setup = inv.SingleSourcingSetup(lead_time=3, demand=SKEWED)
    system = setup.system
    assert isinstance(system, SingleSourcing) and (system.h, system.b, system.l, system.n_states) == (5.0, 495.0, 3, 4)
    assert setup.demand is SKEWED and setup.demand.support == tuple(range(7))
    assert setup.demand.pmf == (0.30, 0.25, 0.17, 0.12, 0.08, 0.05, 0.03)
    model = setup.model()
    assert model.policy.n_states == 4 and model.initial(3).shape == (3, 4)
    # the optimum the NNC is scored against is this instance's: z* from the 4-period demand's 0.99 quantile
    optimum = inv.single_sourcing_optimum(setup)
    assert optimum.level == 15 and optimum.cost == nc.base_stock_cost(system, SKEWED, 15)
    assert inv.single_sourcing_optimum(setup) is optimum  # the setup is hashable: once per setup
    # the default is still the paper's instance
    paper = inv.SingleSourcingSetup()
    assert paper.demand == DiscreteDemand.uniform(0, 4) and paper.system.l == 0
    assert inv.single_sourcing_optimum(paper).level == 4


@pytest.mark.parametrize("kwargs, name", [
    (dict(demand=(0, 1, 2)), "demand"),
    (dict(demand=DiscreteDemand((0,), (1.0,))), "demand"),  # mean 0: no unit follows from it
    (dict(lead_time=-1), "lead_time"),
    (dict(lead_time=1.5), "lead_time"),
    (dict(unit=0.0), "unit"),
    (dict(unit=float("nan")), "unit"),
])
def test_a_setup_refuses_bad_input_when_it_is_made(kwargs, name):
    with pytest.raises(ValueError, match=name):
        inv.SingleSourcingSetup(**kwargs)


def test_the_paper_instance_has_unit_1_and_builds_idinns_network_as_before():
    setup = inv.SingleSourcingSetup()
    assert inv.stock_unit(0, inv.PAPER_DEMAND) == 1.0 and setup.network_unit == 1.0  # exactly: a mean over itself
    assert inv.stock_unit(0, DiscreteDemand.uniform(0, 4)) == 1.0
    torch.manual_seed(0)
    model = setup.model()
    torch.manual_seed(0)  # the network the book trained before the unit existed, built the same way
    before = InventoryNNC(NNC(1, n_states=1, closed_loop=True, hidden=(2,), activation=nn.CELU,
                              output=FloorPositivePart(), output_bias=False), InitialInventory(1, value=0.0))
    assert type(model.policy.output) is FloorPositivePart and str(model) == str(before)
    assert model.state_dict().keys() == before.state_dict().keys()
    assert all(torch.equal(model.state_dict()[k], before.state_dict()[k]) for k in before.state_dict())
    x = torch.arange(-5.0, 10.0).reshape(-1, 1)
    assert torch.equal(model(0, x), before(0, x))


def test_the_unit_is_the_lead_time_demand_mean_over_the_papers():
    assert inv.stock_unit(3, SKEWED) == 4 * SKEWED.mean / inv.PAPER_DEMAND.mean
    assert inv.stock_unit(3, SKEWED) == pytest.approx(3.4, rel=1e-15)  # 4 x 1.7 / 2
    assert inv.stock_unit(0, DiscreteDemand.uniform(0, 8)) == pytest.approx(2.0, rel=1e-15)  # twice the demand
    assert inv.stock_unit(2, inv.PAPER_DEMAND) == pytest.approx(3.0, rel=1e-15)  # three periods of it
    setup = inv.SingleSourcingSetup(lead_time=3, demand=SKEWED)
    assert setup.network_unit == inv.stock_unit(3, SKEWED)
    assert inv.SingleSourcingSetup(lead_time=3, demand=SKEWED, unit=10.0).network_unit == 10.0
    # the network sees the state in that unit and orders in it
    model = setup.model()
    policy, unit = model.policy, setup.network_unit
    assert torch.equal(policy.state_scale, torch.tensor([unit], dtype=torch.float32))
    x = torch.tensor([[12.0, 1.0, 2.0, 3.0], [-4.0, 0.0, 5.0, 1.0], [30.0, 2.0, 2.0, 2.0]])
    with torch.no_grad():
        expected = torch.floor(torch.relu(unit * policy.net(x / unit)))
        assert torch.equal(model(0, x), expected)
    with pytest.raises(ValueError, match="demand"):
        inv.stock_unit(0, (0, 1, 2))
    with pytest.raises(ValueError, match="lead_time"):
        inv.stock_unit(-1, SKEWED)


def test_a_constant_order_on_the_lead_time_3_instance_is_refused_at_once():
    system = SingleSourcing(5.0, 495.0, lead_time=3)
    start = time.perf_counter()
    with pytest.raises(ValueError, match="orders do not fall as the inventory position rises") as raised:
        nc.single_sourcing_policy_cost(system, SKEWED, constant_order(3), [12, 0, 0, 0])
    assert time.perf_counter() - start < 5  # a few hundred periods, not the minutes of max_states states
    message = str(raised.value)
    assert "position_bound=480" in message and "orders 3" in message and "max_states" not in message
    # an order below the mean demand: the backlog drifts down instead
    with pytest.raises(ValueError, match="orders do not rise as the inventory position falls") as raised:
        nc.single_sourcing_policy_cost(system, SKEWED, constant_order(1), [12, 0, 0, 0])
    assert "max_states" not in str(raised.value)
    # a bound of one's own: the first state beyond it ends the search
    with pytest.raises(ValueError, match="position_bound=30 "):
        nc.single_sourcing_policy_cost(system, SKEWED, constant_order(3), [12, 0, 0, 0], position_bound=30)


def test_the_exact_evaluator_refuses_bad_input_before_any_work():
    system = SingleSourcing(lead_time=3)
    policy = nc.BaseStockPolicy(system, 15)
    for bad in (0, -5, 2.5, True):
        with pytest.raises(ValueError, match="position_bound"):
            nc.single_sourcing_policy_cost(system, SKEWED, policy, [0, 0, 0, 0], position_bound=bad)
    with pytest.raises(ValueError, match="demand"):
        nc.single_sourcing_policy_cost(system, SKEWED.support, policy, [0, 0, 0, 0])


def test_a_base_stock_policy_is_still_valued_exactly_on_the_lead_time_3_instance():
    system = SingleSourcing(5.0, 495.0, lead_time=3)
    level = nc.optimal_base_stock(system, SKEWED).level
    closed_form = nc.base_stock_cost(system, SKEWED, level)
    # from an empty pipeline and from far above the level (the stock runs down to it first): the same recurrent
    # states, so the same long-run cost; a linear solve on the chain against a sum over the pmf of the 4-period
    # demand, costs near 49: equal up to rounding, which is about 1e-11 here
    for start in ([0, 0, 0, 0], [level, 0, 0, 0], [60, 0, 0, 0]):
        exact = nc.single_sourcing_policy_cost(system, SKEWED, nc.BaseStockPolicy(system, level), start)
        assert abs(exact - closed_form) < 1e-10
    # a start more than position_bound above the level is the documented refusal, and a larger bound values it
    with pytest.raises(ValueError, match="position_bound"):
        nc.single_sourcing_policy_cost(system, SKEWED, nc.BaseStockPolicy(system, level), [600, 0, 0, 0])
    exact = nc.single_sourcing_policy_cost(system, SKEWED, nc.BaseStockPolicy(system, level), [600, 0, 0, 0],
                                           position_bound=1000)
    assert abs(exact - closed_form) < 1e-10


@pytest.mark.skipif(not os.environ.get("NEURALCONTROL_TRANSFER_CHECK"),
                    reason="3000 epochs, 3 to 5 minutes on one core: run with NEURALCONTROL_TRANSFER_CHECK=1")
def test_the_recipe_transfers_to_lead_time_3_and_a_skewed_demand():
    # the recipe with its default unit (3.4 here), only the learning rate and the epochs changed
    setup = inv.SingleSourcingSetup(lead_time=3, demand=SKEWED, lr=1e-2, epochs=3000)
    run = inv.single_sourcing(0, setup)
    values = run.values()
    assert values["bounded"] == 1.0
    # the exact cost of a stationary policy cannot beat the base-stock optimum (optimal among all policies for
    # single sourcing); a lower value beyond rounding would be an evaluation bug
    assert run.exact_cost >= run.optimum - 1e-9
    assert values["gap"] <= 0.01  # measured: +0.041 % (the kept model from epoch 2567)
    assert math.isfinite(run.exact_cost)
