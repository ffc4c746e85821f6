"""The contact experiment's pieces: the board's restitution (drop test), the fast approach DS,
Proposition 2 from the robot's limits, the protocols of Tables 5.2 / 5.3 and "Run again"."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.contact.assessment import _world
from app.contact.controller import (
    POSTURE_SPREAD,
    THESIS_NORMAL_SPEED_MAX,
    ContactParams,
    random_posture,
)
from app.sim.restitution import (
    MIN_RESTITUTION,
    restitution_dampratio,
    restitution_solref,
    unilateral_restitution,
)
from app.sim.robot_models import ASSETS_DIR
from app.sim.scene_builder import arm_facing_surface
from controllers.approach_ds import ApproachDS
from controllers.contact_modulation import entry_condition, normal_bound, normal_law


def drop_tool(restitution: float, speed: float) -> float:
    """Throw a free wiping tool, tip first, at ``speed`` onto the board (restitution e) and
    return its rebound speed over its approach speed. The tool's gravity is compensated, as
    on the arm, so it meets the board at exactly ``speed``."""
    spec, _ = arm_facing_surface(restitution=restitution)
    board = spec.body("surface")
    holder = spec.worldbody.add_body(
        name="dropped", pos=[board.pos[0], board.pos[1] + 0.3, board.pos[2] + 0.2],
        quat=[0.0, 1.0, 0.0, 0.0],  # tool axis down
    )  # fmt: skip
    holder.add_freejoint()
    tool = mujoco.MjSpec.from_file(str(ASSETS_DIR / "wiping_tool.xml"))
    spec.attach(tool, site=holder.add_site(name="mount"), prefix="drop/")
    model = spec.compile()
    data = mujoco.MjData(model)
    dof = model.jnt_dofadr[model.body("dropped").jntadr[0]] + 2  # vertical speed
    data.qvel[dof] = -speed
    tip, surface = model.geom("drop/tool_tip").id, model.geom("surface").id
    touched = False
    for _ in range(2000):
        mujoco.mj_step(model, data)
        touching = any(
            {int(data.contact[k].geom1), int(data.contact[k].geom2)} == {tip, surface}
            for k in range(data.ncon)
        )
        touched |= touching
        if touched and not touching:
            return float(data.qvel[dof]) / speed
    raise AssertionError("the tool never left the board")


@pytest.mark.parametrize("e", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0])
def test_the_tool_dropped_on_the_board_rebounds_with_the_boards_restitution(e, speed) -> None:
    """Within 0.05: the touch begins somewhere inside a 1 ms physics step, up to ω·dt = 0.2
    rad into the contact spring's swing (measured: 0.16-0.22 for e = 0.2, 0.47-0.52 for 0.5,
    0.79-0.81 for 0.8 between 0.25 and 3 m/s)."""
    assert drop_tool(e, speed) == pytest.approx(e, abs=0.05)


def test_the_unilateral_contact_law_and_its_inverse() -> None:
    assert unilateral_restitution(1.0) == pytest.approx(np.exp(-2.0), rel=1e-12)  # critical
    # Light damping: close to the linear oscillator's exp(-πζ/√(1-ζ²)), a little above it.
    z = 0.02
    linear = np.exp(-np.pi * z / np.sqrt(1 - z * z))
    assert linear < unilateral_restitution(z) < linear + 3 * z
    zs = np.geomspace(0.01, 50.0, 200)
    es = [unilateral_restitution(z) for z in zs]
    assert np.all(np.diff(es) < 0), "more damping, less rebound"
    assert restitution_dampratio(0.0) == pytest.approx(restitution_dampratio(MIN_RESTITUTION))
    with pytest.raises(ValueError, match="restitution"):
        restitution_solref(1.0)


@given(st.floats(0.03, 0.95))
@settings(max_examples=40, deadline=None)
def test_restitution_dampratio_inverts_the_unilateral_law(e: float) -> None:
    assert unilateral_restitution(restitution_dampratio(e)) == pytest.approx(e, abs=1e-9)
    k, b = restitution_solref(e)
    assert k < 0 and b < 0  # MuJoCo's direct form (-stiffness, -damping)


@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.integers(0, 10_000))
@settings(max_examples=40, deadline=None)
def test_approach_ds_speed_cap_and_equilibrium(offset, seed) -> None:
    ds = ApproachDS(speed=2.5)
    aim = np.array([0.5, -0.1, 0.2])
    x = aim + np.asarray(offset)
    v_ref = ds.reference_velocity(x, aim)
    distance = float(np.linalg.norm(aim - x))
    expected = ds.speed if distance >= ds.slowdown else ds.speed * distance / ds.slowdown
    assert np.linalg.norm(v_ref) == pytest.approx(expected, abs=1e-12)
    if distance > 1e-9:  # it points at the aim
        assert v_ref @ (aim - x) == pytest.approx(np.linalg.norm(v_ref) * distance)
    np.testing.assert_allclose(ds.acceleration(aim, np.zeros(3), aim), 0.0, atol=1e-15)
    v = np.random.default_rng(seed).normal(size=3)
    np.testing.assert_allclose(ds.acceleration(x, v, aim), ds.damping * (v_ref - v))


def test_approach_ds_refuses_bad_parameters() -> None:
    with pytest.raises(ValueError, match="speed"):
        ApproachDS(speed=0.0)
    with pytest.raises(ValueError, match="slowdown"):
        ApproachDS(slowdown=float("nan"))


@given(st.integers(0, 10_000))
@settings(max_examples=30, deadline=None)
def test_normal_bound_is_the_largest_normal_speed_of_the_joint_box(seed: int) -> None:
    rng = np.random.default_rng(seed)
    jacobian, bound = rng.normal(size=(3, 7)), rng.uniform(0.5, 3.0, 7)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    best = normal_bound(normal, jacobian, bound)
    vertex = np.sign(normal @ jacobian) * bound  # attains it
    assert abs(normal @ jacobian @ vertex) == pytest.approx(best)
    inside = rng.uniform(-1, 1, (200, 7)) * bound
    assert np.all(np.abs(inside @ jacobian.T @ normal) <= best + 1e-12)


@pytest.fixture(scope="module")
def world():
    return _world(3)


@pytest.mark.parametrize("speed", [1.0, 2.0, 3.5])
def test_proposition_2_from_the_robots_limits_satisfies_eq_5_3_3(world, speed, rng) -> None:
    sim, controller, reference = world
    arm = sim.arms[0]
    controller.set_params(ContactParams.for_protocol("sensed", approach_speed=speed))
    for _ in range(3):
        q0 = random_posture(sim.placements[0].home, rng)
        reference.reset(q0)
        controller.restart(q0)
        m = controller.modulation_params()
        rows, normal = arm.jacobian()[:3], controller.true_plane().normal
        v_max = min(speed, normal_bound(normal, rows, arm.qd_max))
        a_max = normal_bound(normal, rows, arm.acceleration_box())
        assert m.rho == pytest.approx(3 * v_max**2 / a_max)  # (5.3.6)
        assert m.omega == pytest.approx(a_max / (3 * v_max))  # (5.3.7)
        assert entry_condition(-v_max * (1 - 1e-12), m.rho, m.omega)  # (5.3.3), N ᵀx₀ = ρ
        assert not entry_condition(-1.01 * v_max, m.rho, m.omega)  # ... and just so
        # The elastic law from (ρ, -ẋ_max) never asks for more than ẍ_max (Proposition 2).
        elastic = dataclasses.replace(m, impact="elastic")
        d, v, dt, peak = m.rho, -v_max, 1e-4 / m.omega, 0.0
        for _ in range(int(8.0 / m.omega / dt)):
            a = normal_law(d, v, elastic)
            peak = max(peak, abs(a))
            v += dt * a
            d += dt * v
        assert peak <= a_max * (1 + 1e-3)


def test_the_protocols_set_up_tables_5_2_and_5_3() -> None:
    thesis = ContactParams.for_protocol("thesis", eta_bar=0.15)
    m = thesis.modulation
    assert (m.rho, m.delta, m.nu) == (0.2, -0.1, pytest.approx(0.1))  # Table 5.3, §5.4.3
    assert m.omega == pytest.approx(78.0)  # §5.4.3 from (5.3.16) at N ᵀẋ_max = -4 m/s
    assert m.impact == "inelastic" and not thesis.touch_sensing and not thesis.limits_from_robot
    known = ContactParams.for_protocol("thesis").modulation
    assert known.omega == pytest.approx(THESIS_NORMAL_SPEED_MAX / 0.2)  # (5.3.3) with equality
    sensed = ContactParams.for_protocol("sensed", eta_bar=0.15, approach_speed=1.5)
    assert sensed.touch_sensing and sensed.limits_from_robot and sensed.approach.speed == 1.5
    assert sensed.modulation.impact == "uncertain"
    assert sensed.modulation.delta + sensed.modulation.nu == pytest.approx(-0.05)  # δ/2
    with pytest.raises(ValueError, match="protocol"):
        ContactParams.for_protocol("guess")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="η̄"):
        ContactParams.for_protocol("sensed", eta_bar=0.3)


def test_run_again_starts_a_new_approach_and_keeps_the_last_runs_figures(world, rng) -> None:
    sim, controller, reference = world
    arm = sim.arms[0]
    home = np.asarray(sim.placements[0].home)
    controller.set_params(ContactParams.for_protocol("thesis"))
    q0 = random_posture(home, rng)
    assert np.all(np.abs(q0 - home) <= POSTURE_SPREAD) and not np.allclose(q0, home)
    reference.reset(q0)
    controller.restart(q0)
    while controller.telemetry.impacts == 0 and sim.time < 5.0:
        sim.step()
    assert controller.telemetry.impacts == 1
    first = controller.figures()
    assert first.modulated and first.peak_force > 0 and first.contact_error_m is not None
    q1 = random_posture(home, rng)
    reference.reset(q1)
    controller.restart(q1)
    np.testing.assert_allclose(arm.q, q1)
    assert controller.last_runs[True].impacts == first.impacts
    assert controller.telemetry.impacts == 0 and controller.telemetry.peak_force == 0.0
