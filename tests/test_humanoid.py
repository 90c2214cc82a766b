import math

import mujoco
import numpy as np
import pytest

from motions.humanoid import EMBODIMENTS, TIMESTEP, build_model, hinge_names, keypoint_names


@pytest.mark.parametrize("embodiment,nq,nu", [("full_body", 37, 30), ("upper_body", 18, 18)])
def test_sizes_and_options(embodiment, nq, nu):
    m = build_model(embodiment)
    assert (m.nq, m.nu) == (nq, nu)
    assert m.opt.timestep == pytest.approx(TIMESTEP)
    # PD servos, no passive springs or dampers on the joints.
    assert np.all(m.jnt_stiffness == 0) and np.all(m.dof_damping == 0)
    assert np.all(m.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE)
    assert np.all(m.actuator_gainprm[:, 0] == -m.actuator_biasprm[:, 1])  # kp
    assert np.all(m.actuator_biasprm[:, 2] < 0)  # kd
    assert np.all(m.actuator_forcelimited) and np.all(m.actuator_forcerange[:, 1] > 0)


def test_dof_counts():
    names = hinge_names(build_model("full_body"))
    count = lambda prefix: sum(n.startswith(prefix) for n in names)  # noqa: E731
    assert (count("abdomen"), count("neck")) == (3, 3)
    for side in ("right", "left"):
        assert (count(f"{side}_shoulder"), count(f"{side}_elbow"), count(f"{side}_wrist")) == (3, 1, 2)
        assert (count(f"{side}_hip"), count(f"{side}_knee"), count(f"{side}_ankle")) == (3, 1, 2)


def test_conventions_and_stature():
    m = build_model("full_body")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    site = lambda n: d.site(n).xpos  # noqa: E731
    assert site("eyes")[0] > 0.05  # faces +x
    assert site("left_shoulder")[1] > 0 > site("right_shoulder")[1]  # its left is +y
    head_top = site("head")[2] + 0.10  # head sphere radius
    assert head_top == pytest.approx(1.70, abs=0.01)
    assert site("right_toe")[2] == pytest.approx(0.015, abs=0.01)
    assert 55 < m.body_mass.sum() < 75
    assert set(keypoint_names("full_body")) >= {"pelvis", "head", "right_index_tip", "left_index_tip"}


def test_upper_body_is_welded_without_contacts():
    m = build_model("upper_body")
    assert mujoco.mjtJoint.mjJNT_FREE not in set(m.jnt_type)
    assert "right_hip_x" not in hinge_names(m)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for k in range(240):
        if k % 4 == 0:
            d.ctrl[:] = rng.uniform(-1, 1, m.nu)
        mujoco.mj_step(m, d)
    assert d.ncon == 0 and np.isfinite(d.qpos).all()


def test_full_body_stands_on_its_feet():
    m = build_model("full_body")
    d = mujoco.MjData(m)
    for _ in range(24):  # 0.2 s: feet settle on the floor
        mujoco.mj_step(m, d)
    geoms = {m.geom(d.contact[i].geom[j]).name for i in range(d.ncon) for j in range(2)}
    assert {"right_foot", "left_foot", "floor"} <= geoms
    assert d.qpos[2] == pytest.approx(0.955, abs=0.02)


def test_left_ranges_mirror_right():
    m = build_model("full_body")
    for n in hinge_names(m):
        if not n.startswith("right_"):
            continue
        r = m.jnt_range[m.joint(n).id]
        l_ = m.jnt_range[m.joint("left_" + n[6:]).id]
        about_y = abs(m.jnt_axis[m.joint(n).id][1]) > 0.5
        expected = r if about_y else -r[::-1]
        np.testing.assert_allclose(l_, expected, err_msg=n)
    assert math.isclose(m.jnt_range[m.joint("right_elbow").id][1], math.radians(150))


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
def test_build_returns_fresh_models(embodiment):
    a, b = build_model(embodiment), build_model(embodiment)
    a.opt.timestep = 0.5
    assert b.opt.timestep == pytest.approx(TIMESTEP)
