"""The training loop: seeding, the best model as a true copy, checkpoint and resume, bad input."""

import math

import pytest
import torch
from torch import nn

import neuralcontrol as nc


def quadratic_loss(model, epoch):
    # Noisy target: exercises the RNG state that a resumed run must restore.
    x = torch.randn(16, 1)
    return ((model(x) - 3 * x) ** 2).mean()


def make_model():
    torch.manual_seed(1)
    return nn.Linear(1, 1)


def params(model):
    return torch.cat([p.detach().reshape(-1) for p in model.parameters()])


def test_same_seed_same_history():
    a = nc.train(make_model(), quadratic_loss, epochs=30, lr=0.05, seed=3, progress=False)
    b = nc.train(make_model(), quadratic_loss, epochs=30, lr=0.05, seed=3, progress=False)
    c = nc.train(make_model(), quadratic_loss, epochs=30, lr=0.05, seed=4, progress=False)
    assert a.history == b.history and a.history != c.history


def test_best_model_is_a_copy_that_gives_the_best_loss():
    # SGD with a too-large step on w^2 overshoots and diverges: the first epoch is the best one.
    model = nn.Linear(1, 1, bias=False)
    with torch.no_grad():
        model.weight.fill_(1.0)
    result = nc.train(model, lambda m, e: (m.weight**2).sum(), epochs=6, lr=1.5, optimizer="sgd", progress=False)
    assert result.best_epoch == 0 and result.best_loss == 1.0
    assert result.history == [1.0, 4.0, 16.0, 64.0, 256.0, 1024.0]  # w -> -2w each step
    assert float(result.best_model.weight.detach()) == 1.0 and float(result.model.weight.detach()) == 64.0
    assert result.best_model is not result.model
    with torch.no_grad():
        result.model.weight.fill_(7.0)  # the live model moves on; the best one must not follow
    assert float(result.best_model.weight.detach()) == 1.0


def test_resume_from_checkpoint_reproduces_an_uninterrupted_run(tmp_path):
    straight = nc.train(make_model(), quadratic_loss, epochs=20, lr=0.05, seed=0, progress=False)
    path = tmp_path / "run.pt"
    first = nc.train(make_model(), quadratic_loss, epochs=8, lr=0.05, seed=0, checkpoint=path, progress=False)
    assert len(first.history) == 8 and path.exists()
    resumed = nc.train(make_model(), quadratic_loss, epochs=20, lr=0.05, seed=0, checkpoint=path, progress=False)
    assert resumed.resumed_from == 8
    assert resumed.history == straight.history  # weights, Adam's moments and the RNG all restored
    assert torch.equal(params(resumed.model), params(straight.model))
    assert torch.equal(params(resumed.best_model), params(straight.best_model))


def test_interrupted_run_saves_and_resumes(tmp_path):
    straight = nc.train(make_model(), quadratic_loss, epochs=12, lr=0.05, seed=0, progress=False)
    path = tmp_path / "run.pt"

    def interrupting_at(stop_epoch):
        # one loss function for both runs (a checkpoint records the loss's name): Ctrl-C at stop_epoch, or never
        def loss(model, epoch):
            if epoch == stop_epoch:
                raise KeyboardInterrupt
            return quadratic_loss(model, epoch)
        return loss

    with pytest.raises(KeyboardInterrupt):
        nc.train(make_model(), interrupting_at(7), epochs=12, lr=0.05, seed=0, checkpoint=path,
                 checkpoint_every=1000, progress=False)
    resumed = nc.train(make_model(), interrupting_at(None), epochs=12, lr=0.05, seed=0, checkpoint=path,
                       progress=False)
    assert resumed.resumed_from == 7
    assert resumed.history == straight.history
    assert torch.equal(params(resumed.model), params(straight.model))


def test_rmsprop_and_trajectory_loss_train_a_controller():
    system = nc.BevertonHolt()
    loss = nc.trajectory_loss(system, nc.harvest_benefit(system), torch.ones(1, 1), 5, maximize=True)
    model = nc.NNC(1, hidden=(4,), output=nc.SigmoidBound(0, 1), time_range=(0, 4))
    result = nc.train(model, loss, epochs=50, lr=1e-2, optimizer="rmsprop", progress=False)
    assert result.history[-1] < result.history[0]  # -J1 goes down


@pytest.mark.parametrize(
    "kwargs, error, match",
    [({"epochs": 0}, ValueError, "epochs"), ({"lr": -1.0}, ValueError, "lr"),
     ({"optimizer": "lbfgs"}, ValueError, "optimizer")],
)
def test_train_rejects_bad_arguments(kwargs, error, match):
    args = {"epochs": 5, "lr": 0.1}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        nc.train(make_model(), quadratic_loss, progress=False, **args)


def test_train_stops_on_a_nan_loss():
    with pytest.raises(FloatingPointError, match="epoch 0"):
        nc.train(make_model(), lambda m, e: m.weight.sum() * float("nan"), epochs=3, lr=0.1, progress=False)


def test_trajectory_loss_rejects_bad_state():
    system = nc.BevertonHolt()
    with pytest.raises(ValueError, match="x0"):
        nc.trajectory_loss(system, nc.harvest_benefit(system), torch.ones(3), 5)


def test_validation_picks_the_best_validated_model():
    # Training loss and validation disagree on purpose: the loss falls, the validation score is
    # lowest at epoch 4 (w = 1 + 0.1 * 4); the kept model must be that one.
    model = nn.Linear(1, 1, bias=False)
    with torch.no_grad():
        model.weight.fill_(1.0)
    result = nc.train(model, lambda m, e: -m.weight.sum(), epochs=10, lr=0.1, optimizer="sgd", progress=False,
                      validate=lambda m: abs(float(m.weight) - 1.4), validate_every=2)
    assert [e for e, _ in result.validation] == [0, 2, 4, 6, 8, 10]
    assert result.best_epoch == 4 and float(result.best_model.weight.detach()) == pytest.approx(1.4)
    assert result.best_loss == pytest.approx(0.0, abs=1e-6)


def test_a_checkpoint_loads_as_weights_only(tmp_path):
    # nothing in it needs pickled code, so torch's weights-only loader (which runs no code) reads it
    path = tmp_path / "run.pt"
    nc.train(make_model(), quadratic_loss, epochs=3, lr=0.05, seed=0, checkpoint=path, progress=False)
    state = torch.load(path, weights_only=True)
    assert state["format"] == nc.training.CHECKPOINT_FORMAT and state["epoch"] == 3


@pytest.mark.parametrize("content", [b"not a checkpoint at all", b""])
def test_a_damaged_checkpoint_is_named_not_unpickled(tmp_path, content):
    path = tmp_path / "run.pt"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=r"run\.pt.* is not a neuralcontrol checkpoint"):
        nc.train(make_model(), quadratic_loss, epochs=3, lr=0.05, checkpoint=path, progress=False)


def test_a_foreign_checkpoint_is_refused(tmp_path):
    path = tmp_path / "weights.pt"
    torch.save(make_model().state_dict(), path)  # loads as weights, but is no training checkpoint
    with pytest.raises(ValueError, match="weights.pt.* is not a neuralcontrol checkpoint"):
        nc.train(make_model(), quadratic_loss, epochs=3, lr=0.05, checkpoint=path, progress=False)


def test_a_checkpoint_that_executes_code_on_load_is_refused(tmp_path, capsys):
    import pickle

    class Payload:
        def __reduce__(self):
            return (print, ("this ran on load",))

    path = tmp_path / "evil.pt"
    path.write_bytes(pickle.dumps({"format": nc.training.CHECKPOINT_FORMAT, "x": Payload()}, protocol=2))
    with pytest.raises(ValueError, match="evil.pt.* is not a neuralcontrol checkpoint"):
        nc.load_checkpoint(path)
    assert "this ran on load" not in capsys.readouterr().out


def test_an_unwritable_checkpoint_path_fails_before_training(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    calls = []

    def counting_loss(model, epoch):
        calls.append(epoch)
        return quadratic_loss(model, epoch)

    with pytest.raises(ValueError, match="a_file"):
        nc.train(make_model(), counting_loss, epochs=3, lr=0.05, checkpoint=blocker / "run.pt", progress=False)
    with pytest.raises(ValueError, match="is a directory"):
        nc.train(make_model(), counting_loss, epochs=3, lr=0.05, checkpoint=tmp_path, progress=False)
    assert calls == []


@pytest.mark.parametrize("changed, setting", [({"lr": 0.1}, "lr"), ({"optimizer": "sgd"}, "optimizer"),
                                              ({"optimizer_kwargs": {"weight_decay": 1e-3}}, "optimizer_kwargs")])
def test_resuming_with_another_setting_names_it(tmp_path, changed, setting):
    path = tmp_path / "run.pt"
    nc.train(make_model(), quadratic_loss, epochs=3, lr=0.05, seed=0, checkpoint=path, progress=False)
    args = {"epochs": 6, "lr": 0.05, **changed}
    with pytest.raises(ValueError, match=f"written with {setting}="):
        nc.train(make_model(), quadratic_loss, seed=0, checkpoint=path, progress=False, **args)


def test_a_stop_hook_ends_training_before_the_step_of_its_epoch():
    # w -> w - 0.1 * 2w = 0.8 w each step from w = 1: the loss w^2 is 1, 0.64, 0.4096, ...; stopping once it is
    # below 0.5 ends at epoch 2 without its step, so the model holds w = 0.64 and the last loss is that model's.
    model = nn.Linear(1, 1, bias=False).double()
    with torch.no_grad():
        model.weight.fill_(1.0)
    seen = []
    result = nc.train(model, lambda m, e: (m.weight ** 2).sum(), epochs=10, lr=0.1, optimizer="sgd", progress=False,
                      stop=lambda m, epoch, loss: seen.append(epoch) or loss < 0.5)
    assert seen == [0, 1, 2] and len(result.history) == 3
    w = float(result.model.weight.detach())
    assert w == pytest.approx(0.64, rel=1e-15) and result.history[-1] == pytest.approx(w ** 2, rel=1e-15)


def test_smallest_lr_brackets_then_bisects_a_monotone_threshold():
    calls = []

    def reaches(lr):
        calls.append(lr)
        return lr >= 0.37

    lr = nc.smallest_lr(reaches, 0.01, rel_tol=1e-3)
    assert 0.37 <= lr <= 0.37 * (1 + 1e-3)
    assert max(calls) <= 2 * 0.37 * 2  # doubling never goes far past the threshold
    with pytest.raises(ValueError, match="already reaches"):
        nc.smallest_lr(reaches, 1.0)
    with pytest.raises(ValueError, match="start"):
        nc.smallest_lr(reaches, -1.0)


def _dual_sourcing_gradients():
    torch.manual_seed(0)
    system = nc.DualSourcing()
    nnc = nc.NNC(2, n_states=3, closed_loop=True, hidden=(16, 8), activation=torch.nn.CELU,
                 output=nc.BoundedInteger(8), state_scale=10.0)
    init = nc.InitialInventory(3, value=6)
    w = nc.DiscreteDemand.uniform(0, 4).sample((60, 16, 1), generator=torch.Generator().manual_seed(1))
    x, u = nc.rollout(system, init(16), 60, controller=nnc, w=w)
    loss = nc.average_cost_per_period(system, x, u).mean()
    return loss, torch.autograd.grad(loss, list(nnc.parameters()) + list(init.parameters()))


def test_flushed_subnormals_flushes_inside_the_block_only_and_keeps_normal_gradients():
    if not torch.set_flush_denormal(False):
        pytest.skip("this CPU cannot flush subnormals")
    tiny = torch.tensor([1e-39])  # subnormal in float32
    with nc.flushed_subnormals():
        assert (tiny * 1.0).item() == 0.0
        with nc.flushed_subnormals():  # nested: the inner block leaves the outer one's mode alone
            pass
        assert (tiny * 1.0).item() == 0.0
        loss_f, grads_f = _dual_sourcing_gradients()
    assert (tiny * 1.0).item() != 0.0  # restored
    loss, grads = _dual_sourcing_gradients()
    # a closed loop whose values are all normal trains on the same numbers, to the bit
    assert torch.equal(loss, loss_f) and all(torch.equal(g, g_f) for g, g_f in zip(grads, grads_f))


@pytest.mark.parametrize("floor", [0.0, 0.01, 0.1])
def test_cosine_schedule_is_pytorchs_cosine_annealing_in_closed_form(floor):
    # CosineAnnealingLR computes the same curve by a recursion of its own: an independent answer, up to rounding
    epochs, lr = 40, 0.5
    optimizer = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=lr)
    annealing = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=epochs, eta_min=floor * lr)
    schedule = nc.cosine_schedule(epochs, floor)
    for epoch in range(epochs + 1):
        assert math.isclose(schedule(epoch) * lr, optimizer.param_groups[0]["lr"], rel_tol=1e-12, abs_tol=1e-15)
        optimizer.step()
        annealing.step()
    assert schedule(0) == 1.0 and math.isclose(schedule(epochs), floor, abs_tol=1e-15)
    with pytest.raises(ValueError, match="floor"):
        nc.cosine_schedule(10, 1.5)
    with pytest.raises(ValueError, match="epochs"):
        nc.cosine_schedule(0)


def test_train_members_gives_each_seed_the_run_it_would_have_alone():
    # a quadratic of an open-loop NNC's schedule: every member's loss is its own, so the summed step is each member's
    # step, and each best loss equals the one train() records for that seed alone (1e-12: batched products round)
    target = torch.linspace(-0.5, 0.5, 6, dtype=torch.float64)

    def build():
        return nc.NNC(1, hidden=(5,), time_range=(0, 5)).double()

    def members_loss(model, epoch):
        return ((model.schedule(6)[..., 0] - target[:, None]) ** 2).mean(0)  # one loss per member

    together = nc.train_members(build, [3, 8], members_loss, epochs=15, lr=0.05)
    alone = [nc.train(build, lambda m, e: ((m.schedule(6)[:, 0] - target) ** 2).mean(), epochs=15, lr=0.05,
                      seed=seed, progress=False).best_loss for seed in (3, 8)]
    assert together == pytest.approx(alone, rel=1e-12) and together[0] != together[1]
    with pytest.raises(ValueError, match="one loss per member"):
        nc.train_members(build, [3, 8], lambda m, e: members_loss(m, e).sum(), epochs=1, lr=0.05)
    with pytest.raises(ValueError, match="seeds"):
        nc.train_members(build, [], members_loss, epochs=1, lr=0.05)
