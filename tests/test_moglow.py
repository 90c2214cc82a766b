"""MoGlow: exact flow algebra, likelihood training, sampling, conditioning, data and the system."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import torch

from moglow.model import ActNorm, InvertibleLinearLU, MoGlow, MoGlowConfig

TINY = MoGlowConfig(pose_dim=6, control_dim=4, history=3, lookahead=2, flow_steps=3, hidden=16, data_dropout=0.5)


def _perturbed(cfg=TINY, seed=0):
    """A model whose couplings are not the identity (the output layers start at zero)."""
    model = MoGlow(cfg, seed=seed)
    model(*model.condition(*_windows(cfg=cfg, seed=seed + 2)))  # ActNorm's data initialisation
    g = torch.Generator().manual_seed(seed + 1)
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.1 * torch.randn(p.shape, generator=g))
    return model


def _windows(b=5, n=20, cfg=TINY, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(b, n, cfg.pose_dim, generator=g), torch.randn(b, n, cfg.control_dim, generator=g)


def test_cond_dim_and_condition_layout():
    assert TINY.cond_dim == 6 * 3 + 4 * (3 + 1 + 2)
    model = MoGlow(TINY)
    poses = torch.arange(10, dtype=torch.float32)[None, :, None].expand(1, 10, 6)
    ctrl = 100 + torch.arange(10, dtype=torch.float32)[None, :, None].expand(1, 10, 4)
    x, cond = model.condition(poses, ctrl)
    assert x.shape == (1, 10 - 3 - 2, 6) and cond.shape == (1, 5, TINY.cond_dim)
    # output frame t = 3 (first): history poses 0, 1, 2 (oldest first), control frames 0 … 5
    assert x[0, 0, 0] == 3
    np.testing.assert_array_equal(cond[0, 0, :18].reshape(3, 6)[:, 0].numpy(), [0, 1, 2])
    np.testing.assert_array_equal(cond[0, 0, 18:].reshape(6, 4)[:, 0].numpy(), [100, 101, 102, 103, 104, 105])
    with pytest.raises(ValueError, match="too short"):
        model.condition(poses[:, :5], ctrl[:, :5])


def test_invertibility_on_random_data():
    model = _perturbed()
    x, cond = model.condition(*_windows())
    z, _ = model(x, cond)
    back, _ = model.inverse(z, cond)
    assert (back - x).abs().max() < 1e-4
    assert (z - x).abs().max() > 1e-2  # the flow did something


def test_log_determinant_matches_autograd_jacobian():
    model = _perturbed()
    x, cond = model.condition(*_windows(b=1, n=9))
    f = lambda v: model(v.reshape(x.shape), cond)[0].reshape(-1)  # noqa: E731  (couples frames via the LSTM)
    jac = torch.autograd.functional.jacobian(f, x.reshape(-1))
    _, logabs = torch.linalg.slogdet(jac.double())
    assert float(model(x, cond)[1].detach()) == pytest.approx(float(logabs), abs=1e-3)


def test_actnorm_initialises_to_unit_variance_and_lu_is_orthogonal_at_start():
    x = 3.0 + 2.0 * torch.randn(64, 7, 5, generator=torch.Generator().manual_seed(0))
    norm = ActNorm(5)
    y, logdet = norm(x)
    flat = y.reshape(-1, 5)
    np.testing.assert_allclose(flat.mean(0).detach().numpy(), 0.0, atol=1e-5)
    np.testing.assert_allclose(flat.std(0).detach().numpy(), 1.0, atol=1e-4)
    assert float(logdet[0].detach()) == pytest.approx(7 * float(norm.logs.sum().detach()))
    w = InvertibleLinearLU(5, torch.Generator().manual_seed(0)).weight()
    np.testing.assert_allclose((w @ w.T).detach().numpy(), np.eye(5), atol=1e-5)


def test_likelihood_decreases_over_a_few_steps_on_a_tiny_set():
    torch.manual_seed(0)
    model = MoGlow(TINY, seed=0)
    poses, ctrl = _windows(b=8, n=16)
    poses = poses.cumsum(1) * 0.3  # smooth-ish sequences: something to learn
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(0)
    losses = []
    for _ in range(60):
        loss = model.nll_bits_per_frame(poses, ctrl, generator=g)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert np.mean(losses[-5:]) < np.mean(losses[:5]) - 1.0


def test_sampling_shapes_determinism_and_is_the_inverse_of_the_likelihood_path():
    model = _perturbed()
    model.eval()
    _, ctrl = _windows(b=3, n=12)
    hist = torch.zeros(3, TINY.history, TINY.pose_dim)
    a = model.sample(ctrl, hist, temperature=0.7, generator=torch.Generator().manual_seed(5))
    b = model.sample(ctrl, hist, temperature=0.7, generator=torch.Generator().manual_seed(5))
    c = model.sample(ctrl, hist, temperature=0.7, generator=torch.Generator().manual_seed(6))
    assert a.shape == (3, 12, TINY.pose_dim) and torch.equal(a, b) and not torch.equal(a, c)
    # the frame-by-frame stateful synthesis equals the windowed forward pass: encoding the sampled
    # sequence gives back the noise that made it
    g = torch.Generator().manual_seed(5)
    noise = torch.stack([torch.randn(3, 1, TINY.pose_dim, generator=g)[:, 0] * 0.7 for _ in range(12)], dim=1)
    ctrl_pad = torch.cat([ctrl[:, :1].expand(3, TINY.history, -1), ctrl, ctrl[:, -1:].expand(3, TINY.lookahead, -1)], 1)
    poses_pad = torch.cat([hist, a, torch.zeros(3, TINY.lookahead, TINY.pose_dim)], 1)
    x, cond = model.condition(poses_pad, ctrl_pad)
    z, _ = model(x, cond)
    assert (z - noise).abs().max() < 1e-3
    with pytest.raises(ValueError, match="history must have shape"):
        model.sample(ctrl, hist[:, :2])


def test_conditioning_is_used():
    model = _perturbed()
    model.eval()
    _, ctrl = _windows(b=1, n=10)
    other = ctrl.clone()
    other[..., :3] += 1.5  # another target
    hist = torch.zeros(1, TINY.history, TINY.pose_dim)
    a = model.sample(ctrl, hist, generator=torch.Generator().manual_seed(0))
    b = model.sample(other, hist, generator=torch.Generator().manual_seed(0))
    assert (a - b).abs().max() > 1e-2


def test_data_windows_follow_the_paper():
    from motions.dataset import load_dataset
    from moglow.data import build_data, clip_sequence, poses_to_qpos, validation_windows, WindowSpec

    ds = load_dataset()
    train = ds.split("train")
    data = build_data(train)
    assert data.poses.shape == (len(train) * 5, 120, 18) and data.controls.shape == (len(train) * 5, 120, 4)
    np.testing.assert_allclose(data.poses.reshape(-1, 18).mean(0), 0.0, atol=1e-4)
    assert set(np.unique(data.controls[..., 3])) == {-1.0, 1.0}
    # the first clip at 20 fps: the indicator turns on at its raise, after the 1 s pad
    poses, _, ind = clip_sequence(train[0], WindowSpec())
    raise_frame = 20 + int(math.ceil(train[0].phase_bounds[0] / train[0].fps * 20 - 1e-9))
    assert ind[raise_frame - 1] == -1 and ind[raise_frame] == 1
    # joint angles reconstruct the clip's keypoints exactly (FK of the clip's own qpos at 20 fps)
    from motions.kinematics import full_body_kinematics

    qpos = poses_to_qpos(data.meta, data.meta.pose_scaler.apply(poses[None, 20:23]))[0]
    kp = full_body_kinematics().keypoints(qpos)
    np.testing.assert_allclose(kp, train[0].keypoints[[0, 3, 6]], atol=1e-4)
    vp, vc = validation_windows(data, ds.split("test"))
    assert vp.shape[1:] == (120, 18) and len(vp) == len(ds.split("test")) * 5


def test_training_cli_resume_and_system(tmp_path):
    from pointing_task.evaluation import load_system

    def train(steps, *extra):
        return subprocess.run([sys.executable, "-m", "experiments.cli", "train", "experiments/moglow.yaml", "--out",
                               str(tmp_path), "--set", f"steps={steps}", "--set", "validate_every=3", "--set",
                               "threads=1", "--set", "moglow.flow_steps=2", "--set", "moglow.hidden=16", "--set",
                               "warmup_steps=2", *extra], capture_output=True, text=True, timeout=600)

    r = train(6)
    assert r.returncode == 0, r.stderr[-2000:]
    run = tmp_path / "moglow"
    facts = json.loads((run / "train.json").read_text())
    assert facts["steps"] == 6 and np.isfinite(facts["kept"]["test_nll_bits"]) and facts["kept"]["step"] == facts["best_step"] and (run / "moglow.pt").exists()
    r = train(9, "--resume", str(run))
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads((run / "train.json").read_text())["steps"] == 9  # continued from step 6
    system = load_system("moglow", run=str(run))
    targets = np.array([[2.0, -0.5, 1.4], [1.8, 0.9, 0.8]])
    a, b = system.generate(targets), system.generate(targets)
    assert len(a) == 2 and all(m.fps == 20.0 and m.qpos.shape[1] == 37 and np.isfinite(m.keypoints).all() for m in a)
    np.testing.assert_array_equal(a[0].keypoints, b[0].keypoints)  # seeded
    assert not np.allclose(a[0].keypoints, a[1].keypoints)
