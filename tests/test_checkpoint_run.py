"""A checkpoint records what defines its run (model, seed, loss) and resumes only into the same run."""

import re

import pytest
import torch
from torch import nn

import neuralcontrol as nc

ADVICE = "resume with the same run (the same model, seed and loss) or use a new checkpoint file"


def nnc(hidden=(4,), activation=nn.ReLU, time_range=(0, 4)):
    return lambda: nc.NNC(1, hidden=hidden, activation=activation, output=nc.SigmoidBound(0, 1),
                          time_range=time_range)


def harvest_loss(system=None, c=10.0, T=5):
    system = system or nc.BevertonHolt()
    return nc.trajectory_loss(system, nc.harvest_benefit(system, c=c), torch.ones(2, 1), T, maximize=True)


def nodec(time_range=(0, 2)):
    return lambda: nc.NODEC(1, hidden=(4,), time_range=time_range, init="kaiming")


def reach(target):
    # a cost of one's own: the squared distance of the final state from target, plus the control's energy
    goal = torch.tensor(target)

    def cost(solution):
        return ((solution.x[-1] - goal) ** 2).sum(-1) + (solution.u[..., 0] ** 2).mean(0)

    return cost


def cubic_loss(cost=None, **solver):
    solver = {"method": "rk4", "options": {"step_size": 0.25}, **solver}
    return nc.solution_loss(nc.CubicVelocity(), cost or reach([0.3875, 0.25]), torch.tensor([[0.0, 1.0]]),
                            torch.linspace(0, 2, 5), **solver)


def run(path, build, loss, *, epochs=3, seed=0):
    return nc.train(build, loss, epochs=epochs, lr=1e-2, seed=seed, checkpoint=path, progress=False)


def params(model):
    return torch.cat([p.detach().reshape(-1) for p in model.parameters()])


def refused(path, build, loss, match, *, seed=0):
    """Resuming another run raises the ValueError naming ``match`` and leaves the checkpoint as it was."""
    before = path.read_bytes()
    with pytest.raises(ValueError, match=match) as error:
        run(path, build, loss, epochs=6, seed=seed)
    assert ADVICE in str(error.value)
    assert path.read_bytes() == before


@pytest.mark.parametrize("build, loss", [(nnc(), harvest_loss), (nodec(), cubic_loss)], ids=["nnc", "nodec"])
def test_the_same_run_resumes_to_the_uninterrupted_history(tmp_path, build, loss):
    straight = nc.train(build, loss(), epochs=8, lr=1e-2, seed=0, progress=False)
    path = tmp_path / "run.pt"
    first = run(path, build, loss(), epochs=3)
    assert first.history == straight.history[:3]  # recording the run changes nothing a fresh run computes
    resumed = run(path, build, loss(), epochs=8)  # the model and loss built anew, as after a restart
    assert resumed.resumed_from == 3
    assert resumed.history == straight.history
    assert torch.equal(params(resumed.model), params(straight.model))


def test_recording_the_run_leaves_a_fresh_noisy_run_unchanged(tmp_path):
    # a loss that draws from torch's generator after the seeded build: recording must not draw or reorder draws
    def noisy(model, epoch):
        x = torch.randn(8, 1)
        return ((model(epoch, x) + x) ** 2).mean()

    def build():
        return nc.NNC(1, n_states=1, closed_loop=True, hidden=(4,))

    plain = nc.train(build, noisy, epochs=6, lr=1e-2, seed=0, progress=False)
    recorded = run(tmp_path / "run.pt", build, noisy, epochs=6)
    assert recorded.history == plain.history
    assert torch.equal(params(recorded.model), params(plain.model))


def test_a_checkpoint_records_the_run_as_weights_only_data(tmp_path):
    path = tmp_path / "run.pt"
    loss = cubic_loss(cost=nc.ContinuousCost(running=lambda t, x, u: (u ** 2).sum(-1)))
    run(path, nodec(), loss, epochs=1)
    state = torch.load(path, weights_only=True)  # no object pickled: the weights-only loader reads it all
    assert state["format"] == nc.training.CHECKPOINT_FORMAT
    assert state["run"]["seed"] == 0
    assert state["run"]["loss"]["run_definition"] == loss.run_definition
    assert state["run"]["loss"]["run_definition"]["solver"] == {"method": "rk4", "rtol": 1e-7, "atol": 1e-9,
                                                                "options": {"step_size": 0.25}, "adjoint": False}
    model = state["run"]["model"]
    assert model["class"] == "neuralcontrol.controllers.nodec.NODEC"
    assert model["modules"]["(model)"]["attributes"]["init"] == "kaiming"
    assert model["tensors"]["net.0.weight"] == {"shape": [4, 1], "dtype": "torch.float32"}


@pytest.mark.parametrize("other, field", [
    (nn.Tanh, r"model\.modules\['net\.1'\]\.class is 'torch\.nn\.modules\.activation\.ReLU' in the checkpoint, "
              r"'torch\.nn\.modules\.activation\.Tanh' in this run"),
    (lambda: nn.ReLU(inplace=True), r"model\.modules\['net\.1'\]\.attributes\.inplace is False in the checkpoint, "
                                    r"True in this run"),
], ids=["class", "option"])
def test_another_activation_is_refused(tmp_path, other, field):
    path = tmp_path / "run.pt"
    run(path, nnc(activation=nn.ReLU), harvest_loss())
    refused(path, nnc(activation=other), harvest_loss(), field)


def test_another_time_range_is_refused(tmp_path):
    # a NODEC keeps time_range as the midpoint and half-width it maps onto [-1, 1]
    path = tmp_path / "run.pt"
    run(path, nodec(time_range=(0, 2)), cubic_loss())
    refused(path, nodec(time_range=(0, 4)), cubic_loss(),
            r"model\.modules\['\(model\)'\]\.attributes\.time_offset is 1\.0 in the checkpoint, 2\.0 in this run; "
            r"model\.modules\['\(model\)'\]\.attributes\.time_scale is 1\.0 in the checkpoint, 2\.0 in this run")


def test_another_seed_is_refused(tmp_path):
    path = tmp_path / "run.pt"
    run(path, nnc(), harvest_loss(), seed=0)
    refused(path, nnc(), harvest_loss(), r"seed is 0 in the checkpoint, 1 in this run", seed=1)


def test_another_hidden_shape_is_refused_before_any_epoch(tmp_path):
    path = tmp_path / "run.pt"
    run(path, nnc(hidden=(4,)), harvest_loss())
    calls = []
    inner = harvest_loss()

    def counted(model, epoch):
        calls.append(epoch)
        return inner(model, epoch)

    with pytest.raises(ValueError, match=r"model\.tensors\['net\.0\.weight'\]\.shape is \[4, 1\] in the checkpoint, "
                                         r"\[5, 1\] in this run"):
        run(path, nnc(hidden=(5,)), counted, epochs=6)  # not torch's RuntimeError from load_state_dict
    assert calls == []


def test_another_buffer_value_is_refused(tmp_path):
    # NNC's state_scale is a buffer: load_state_dict would overwrite it with the checkpoint's without a word
    def closed(scale):
        return lambda: nc.NNC(1, n_states=1, closed_loop=True, hidden=(4,), output=nc.SigmoidBound(0, 1),
                              state_scale=scale)

    path = tmp_path / "run.pt"
    run(path, closed(10.0), harvest_loss())
    refused(path, closed(5.0), harvest_loss(), r"model\.tensors\['state_scale'\]\.sha256 is '[0-9a-f]{64}' in the "
                                               r"checkpoint, '[0-9a-f]{64}' in this run")


@pytest.mark.parametrize("changed, field", [
    ({"c": 5.0}, r"loss\.run_definition\.cost\.attributes\.running\.closure\.c is 10\.0 in the checkpoint, "
                 r"5\.0 in this run"),
    ({"system": nc.BevertonHolt(r=2.0)}, r"loss\.run_definition\.system\.attributes\.r is 1\.5 in the checkpoint, "
                                         r"2\.0 in this run"),
    ({"T": 6}, r"loss\.run_definition\.T is 5 in the checkpoint, 6 in this run"),
], ids=["cost", "system", "T"])
def test_another_trajectory_loss_is_refused(tmp_path, changed, field):
    path = tmp_path / "run.pt"
    run(path, nnc(), harvest_loss())
    refused(path, nnc(), harvest_loss(**changed), field)


@pytest.mark.parametrize("changed, field", [
    ({"method": "euler"}, r"loss\.run_definition\.solver\.method is 'rk4' in the checkpoint, 'euler' in this run"),
    ({"options": {"step_size": 0.125}}, r"loss\.run_definition\.solver\.options\.step_size is 0\.25 in the "
                                        r"checkpoint, 0\.125 in this run"),
    ({"rtol": 1e-5}, r"loss\.run_definition\.solver\.rtol is 1e-07 in the checkpoint, 1e-05 in this run"),
    ({"atol": 1e-6}, r"loss\.run_definition\.solver\.atol is 1e-09 in the checkpoint, 1e-06 in this run"),
    ({"cost": reach([0.5, 0.25])}, r"loss\.run_definition\.cost\.closure\.goal\.sha256 is '[0-9a-f]{64}' in the "
                                   r"checkpoint, '[0-9a-f]{64}' in this run"),
    ({"cost": nc.ContinuousCost(running=lambda t, x, u: (u ** 2).sum(-1))},
     r"loss\.run_definition\.cost\.function is 'test_checkpoint_run\.reach\.<locals>\.cost' in the checkpoint, "
     r"absent in this run"),
], ids=["method", "options", "rtol", "atol", "cost-values", "cost-object"])
def test_another_solution_loss_is_refused(tmp_path, changed, field):
    path = tmp_path / "run.pt"
    run(path, nodec(), cubic_loss())
    refused(path, nodec(), cubic_loss(**changed), field)


def test_naming_a_solver_default_is_the_same_run(tmp_path):
    path = tmp_path / "run.pt"
    run(path, nodec(), cubic_loss())
    assert run(path, nodec(), cubic_loss(rtol=1e-7, adjoint=False), epochs=4).resumed_from == 3


def test_another_loss_function_is_refused(tmp_path):
    def squared(model, epoch):
        return (model.schedule(3) ** 2).mean()

    def absolute(model, epoch):
        return model.schedule(3).abs().mean()

    path = tmp_path / "run.pt"
    run(path, nnc(), squared)
    refused(path, nnc(), absolute, r"loss\.function is 'test_checkpoint_run\.test_another_loss_function_is_refused"
                                   r"\.<locals>\.squared' in the checkpoint, '.*\.absolute' in this run")


def test_a_checkpoint_of_the_old_format_is_refused_naming_both_formats(tmp_path):
    path = tmp_path / "run.pt"
    run(path, nnc(), harvest_loss())
    state = torch.load(path, weights_only=True)
    state["format"] = "neuralcontrol.train checkpoint 1"  # what the format without the run's definition wrote
    del state["run"]
    torch.save(state, path)
    expected = re.escape(nc.training.CHECKPOINT_FORMAT)
    with pytest.raises(ValueError, match=rf"run\.pt' has the format 'neuralcontrol\.train checkpoint 1', this "
                                         rf"version of neuralcontrol reads '{expected}'.*new checkpoint file"):
        run(path, nnc(), harvest_loss(), epochs=6)
