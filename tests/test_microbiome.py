"""The library pieces of the microbiome's treatment course: the piecewise dosing controller (nc.Dosing) and the
joined solution of a piecewise solve (nc.stitch), against the closed form of a one-species gLV equation."""

import math

import pytest
import torch

import neuralcontrol as nc

B, EPS, X0 = 0.5, (-1.0, -0.3), 2.0  # growth, susceptibilities to the two drugs, initial abundance


def one_species():
    # no interaction: dx/dt = x (b + eps_1 u_1 + eps_2 u_2), so ln x(t) = ln x0 + b t + the integral of eps . u
    return nc.GeneralizedLotkaVolterra([B], [[0.0]], [list(EPS)])


def exact(t: float) -> float:
    # drug 1 at dose 1 on [0, 1], then drug 2 at dose t on [1, 2]: integral of eps . u = eps_1 min(t, 1)
    # + eps_2 (t^2 - 1) / 2 after t = 1
    exponent = B * t + EPS[0] * min(t, 1.0) + (EPS[1] * (t * t - 1) / 2 if t > 1 else 0.0)
    return X0 * math.exp(exponent)


def grid(t0, t1, n):
    return torch.linspace(t0, t1, n, dtype=torch.float64)


def test_microbiome_dosing_pieces_stitched_follow_the_closed_form():
    x0 = torch.tensor([[X0]], dtype=torch.float64)
    pieces = nc.solve_piecewise(one_species(), x0, [(nc.Dosing(1.0, 0.0), grid(0.0, 1.0, 11)),
                                                    (nc.Dosing(0.0, lambda t: t), grid(1.0, 2.0, 21))],
                                rtol=1e-12, atol=1e-14)
    whole = nc.stitch(pieces)
    t = torch.cat([grid(0.0, 1.0, 11), grid(1.0, 2.0, 21)[1:]])
    assert torch.equal(whole.t, t) and whole.x.shape == (31, 1, 1) and whole.u.shape == (31, 1, 2)
    reference = torch.tensor([exact(float(s)) for s in t], dtype=torch.float64)
    # dopri5 at rtol 1e-12 over two days of smooth exponential growth: far inside 1e-9 relative
    assert torch.allclose(whole.x[:, 0, 0], reference, rtol=1e-9, atol=0)
    # the doses as given, the switch point (t = 1) with the first piece's control
    first = t <= 1.0
    assert torch.equal(whole.u[:, 0, 0], first.to(torch.float64))
    assert torch.equal(whole.u[:, 0, 1], torch.where(first, torch.zeros_like(t), t))
    assert whole.evaluations == sum(p.evaluations for p in pieces) and whole.solver == pieces[0].solver


def test_microbiome_dosing_doses_every_trajectory_at_once_or_per_time():
    dosing = nc.Dosing(0.25, lambda t: 2 * t)
    t, x = grid(0.0, 1.0, 5), torch.ones(5, 3, 1, dtype=torch.float64)  # a batch of three trajectories
    along = dosing.trajectory(t, x)
    assert along.shape == (5, 3, 2) and dosing.n_controls == 2
    assert torch.equal(along, torch.stack([dosing(tk, xk) for tk, xk in zip(t, x)]))
    assert torch.equal(along[:, 1], torch.stack([torch.full((5,), 0.25, dtype=torch.float64), 2 * t], dim=1))


def test_microbiome_dosing_and_stitch_refuse_bad_input():
    with pytest.raises(ValueError, match="doses"):
        nc.Dosing()
    with pytest.raises(ValueError, match=r"doses\[1\]"):
        nc.Dosing(0.0, float("nan"))
    with pytest.raises(ValueError, match=r"doses\[0\]"):
        nc.Dosing(-1.0)
    with pytest.raises(ValueError, match=r"doses\[0\]"):
        nc.Dosing("clindamycin")
    with pytest.raises(ValueError, match=r"doses\[0\]\(t\)"):
        nc.Dosing(lambda t: t[:1]).at(grid(0.0, 1.0, 3))
    with pytest.raises(ValueError, match="solutions"):
        nc.stitch([])
    x0 = torch.tensor([[X0]], dtype=torch.float64)
    a = nc.solve(one_species(), nc.Dosing(1.0, 0.0), x0, grid(0.0, 1.0, 3))
    b = nc.solve(one_species(), nc.Dosing(0.0, 0.0), a.x[-1], grid(1.5, 2.0, 3))
    with pytest.raises(ValueError, match=r"solutions\[1\] starts at t = 1.5"):
        nc.stitch([a, b])
    c = nc.solve(one_species(), nc.Dosing(0.0, 0.0), x0, grid(1.0, 2.0, 3))
    with pytest.raises(ValueError, match="state"):
        nc.stitch([a, c])
    with pytest.raises(ValueError, match=r"solutions\[1\] must be a Solution"):
        nc.stitch([a, "b"])


def write_glv(folder, order=("A", "B")):
    (folder / "species_parameters.csv").write_text(
        "index0,abbrev,paper_name,stein_csv_name,growth_rate_b_per_day,clindamycin_susceptibility_eps_per_day,"
        "targeted_antibiotic_susceptibility\n0,A,Alpha,alpha,0.5,-1.5,0.0\n1,B,Beta,beta,0.25,0.0,-2.0\n")
    (folder / "interaction_matrix.csv").write_text(
        f",{order[0]},{order[1]}\n{order[0]},-1.0,0.125\n{order[1]},0.375,-0.5\n")
    (folder / "initial_conditions_stein_t0.csv").write_text("ic_number,A,B\n1,0.1,0.2\n5,0.3,0.4\n")


def test_load_glv_reads_stein_parameters_in_the_species_order(tmp_path):
    write_glv(tmp_path)
    data = nc.load_glv(tmp_path, 5)
    assert data.abbrev == ["A", "B"] and data.names == ["Alpha", "Beta"]
    assert data.growth.tolist() == [0.5, 0.25] and data.x0.tolist() == [0.3, 0.4]
    assert data.interactions.tolist() == [[-1.0, 0.125], [0.375, -0.5]]
    assert data.susceptibility.tolist() == [[-1.5, 0.0], [0.0, -2.0]]  # clindamycin, the targeted antibiotic
    x = torch.tensor([[0.3, 0.4]], dtype=torch.float64)
    # dx/dt = x (b + M x) without drugs: (0.3 (0.5 - 0.3 + 0.05), 0.4 (0.25 + 0.1125 - 0.2))
    rhs = data.system().f(torch.tensor(0.0), x, torch.zeros(1, 2, dtype=torch.float64))
    # 1e-14: the decimal inputs round in binary
    assert torch.allclose(rhs, torch.tensor([[0.075, 0.065]], dtype=torch.float64), rtol=1e-14, atol=0)
    with pytest.raises(ValueError, match="ic_number"):
        nc.load_glv(tmp_path, 2)
    write_glv(tmp_path, order=("B", "A"))
    with pytest.raises(ValueError, match="species order"):
        nc.load_glv(tmp_path, 5)
