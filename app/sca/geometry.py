"""Exact arm-to-arm distances of a two-arm model (thesis §4.5; issue 12, deliverable 1).

Final interface (other modules build on these signatures)::

    PairDistances(distance, point_a, point_b, normal, body_a, body_b, exact, pair)  # (P,), (P, 3)
    geometry = ArmArmGeometry(model, arms)     # arms: the two `app.sim.robot.Arm` of the model
    geometry.distances(data, exact_within=0.3) -> PairDistances   # every pair of the list
    geometry.minimum(data) -> float            # exact minimum over all pairs
    geometry.closest(data) -> PairDistances    # the one pair that realises the minimum (P = 1)
    geometry.distance_jacobian(data, pairs) -> (P, 14)  # ∂distance/∂[q₀, q₁] at the witnesses
    segment_distances(a0, a1, ra, b0, b1, rb) -> PairDistances    # capsules in closed form

The learned boundary's side (same issue)::

    features = app.sca.features.SCAFeatures(arms)     # features() -> Features(values (36,),
                                                      #   jacobian (36, 14)); .values() only
    app.sca.features.feature_points(arms) -> ((36,), (36, 14))     # one-shot form
    boundary = controllers.sca_boundary.SCABoundary.load(app.sca.learning.SCA_BOUNDARY_PATH)
    clearance, grad_f = boundary.value_and_gradient(values)   # m, (36,); conservative
    grad_q = jacobian.T @ grad_f                              # (14,) = Σ_k J_{p_k}ᵀ ∂Γ/∂p_k

The pair list holds every collision geom of arm 0 (base, links, hand) against every one of
arm 1, except pairs that can never come within `REACH_CULL_DISTANCE` whatever the joints
do (a rigorous bound, see `_reach_radii`). The physics collides exactly these pairs too
once `app.sim.scene_builder.two_arms` has enabled arm–arm contact.

Distances are computed from the geoms' world frames (``data.geom_xpos``/``geom_xmat``, so
``mj_kinematics`` must have run). Broadphase: spheres about each geom's centre, one that
encloses it and one inside it, give every pair a lower and an upper bound from one (22, 22)
grid of centre distances.

- `minimum` / `closest`: the candidates whose lower bound is below the smallest upper bound
  (a dozen of ~455), in increasing order of that bound, each measured exactly by MuJoCo's
  convex collider (``mj_geomDistance``), stopping once a bound cannot beat the best.
  Deviation from the brief (ours, measured): one ``mj_geomDistance`` call costs about as
  much as one numpy operation on this machine (1–2.5 µs), so a dozen calls beat the
  vectorised closed form (~40 numpy operations whatever the pair count) by about 3×, and
  they are exact for every geom type. MuJoCo is still the oracle of the tests, which check
  the broadphase never loses the minimum. Measured again (issue 25, load ~4): at random
  configurations 23 candidates and 14.5 calls (medians); with the hands crossing after a
  swap ~40 calls, where the closed form as a tighter bound first (10 calls left) still cost
  10 % more than the calls it saved.
- `distances` (every pair, for per-pair rows): capsules and spheres (a sphere is a capsule
  of zero length) in closed form, vectorised: the closest points of two segments (Ericson,
  *Real-Time Collision Detection*, §5.1.9), minus the radii; signed, negative is
  penetration depth along the normal. Cylinders (the arms' base and link 7) and boxes (the
  palm) are first bounded by an enclosing capsule (a cylinder's own axis and radius; a
  box's longest axis and the half diagonal of its cross-section), a lower bound, then made
  exact with ``mj_geomDistance`` where it is below ``exact_within``. Pairs beyond that keep
  a lower bound (``PairDistances.exact`` False).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from app.sim.robot import N_JOINTS, Arm

REACH_CULL_DISTANCE = 0.5
"""Pairs whose reach bounds keep them this far apart at every configuration are left out (m).
(ours): above the learned boundary's 0.3 m clip and any avoidance margin, so the minimum is
exact wherever avoidance acts; above it `minimum` returns the minimum over the kept pairs."""

EXACT_WITHIN = 0.3
"""Default distance (m) below which every pair in `distances` is exact (ours): wider than the
activation margin of any per-pair avoidance row, so the rows never see a lower bound."""

_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_PARALLEL_EPS = 1e-12  # squared lengths / determinants below this are treated as degenerate


class PairDistances(NamedTuple):
    """Signed distances of geom pairs with their witness points and normals (world frame)."""

    distance: np.ndarray  # (P,) m, negative = penetration
    point_a: np.ndarray  # (P, 3) witness on arm 0's geom
    point_b: np.ndarray  # (P, 3) witness on arm 1's geom
    normal: np.ndarray  # (P, 3) unit, from a to b
    body_a: np.ndarray  # (P,) MuJoCo body ids of the geoms (Jacobians at the witnesses)
    body_b: np.ndarray
    exact: np.ndarray  # (P,) bool: False where the entry is a lower bound (see `distances`)
    pair: np.ndarray  # (P,) index into the geometry's pair list (geom_a, geom_b)


def _any_perpendicular(v: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each row of ``v`` (rows may be zero)."""
    helper = np.where(np.abs(v[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    w = np.cross(v, helper)
    norm = np.linalg.norm(w, axis=1, keepdims=True)
    return np.where(norm > 1e-9, w / np.maximum(norm, 1e-300), [[0.0, 0.0, 1.0]])


def segment_distances(
    a0: np.ndarray,
    a1: np.ndarray,
    radius_a: np.ndarray,
    b0: np.ndarray,
    b1: np.ndarray,
    radius_b: np.ndarray,
) -> PairDistances:
    """Signed distance of capsules (segments ``a0a1``, ``b0b1`` swept by the radii), (P, 3).

    Closest points of two segments in closed form (Ericson §5.1.9): s on segment a against
    the line of b, t for that s, and s again if t had to be clamped. A zero-length segment (a
    sphere) enters with its squared length floored at `_PARALLEL_EPS`, which reproduces the
    book's special cases; parallel axes take s = 0 (any s is closest there). When the axes
    intersect the normal is any unit vector perpendicular to them (the depth is exact, the
    direction arbitrary). Body ids are left -1 (the caller knows them).
    """
    d1 = a1 - a0
    d2 = b1 - b0
    vectors = np.stack((d1, d2, a0 - b0), axis=1)
    gram = vectors @ vectors.transpose(0, 2, 1)  # the dot products of d₁, d₂, r at once
    a = np.maximum(gram[:, 0, 0], _PARALLEL_EPS)
    e = np.maximum(gram[:, 1, 1], _PARALLEL_EPS)
    b, c, f = gram[:, 0, 1], gram[:, 0, 2], gram[:, 1, 2]
    denom = a * e - b * b
    parallel = denom <= _PARALLEL_EPS * a * e
    denom[parallel] = np.inf  # s = 0 there
    s = np.clip((b * f - c * e) / denom, 0.0, 1.0)
    t = (b * s + f) / e
    # t outside [0, 1]: clamp it and take the s closest to that end of segment b.
    s = np.where(t < 0.0, -c / a, np.where(t > 1.0, (b - c) / a, s)).clip(0.0, 1.0)
    t = t.clip(0.0, 1.0)
    ca = a0 + s[:, None] * d1
    cb = b0 + t[:, None] * d2
    gap = cb - ca
    centre_distance = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    touching = centre_distance <= 1e-12
    if touching.any():
        # Axes that meet: a normal perpendicular to both puts the witnesses on both surfaces.
        across = np.cross(d1[touching], d2[touching])
        length = np.linalg.norm(across, axis=1, keepdims=True)
        either = np.where(gram[touching, :1, 0] > 0, d1[touching], d2[touching])
        gap[touching] = np.where(
            length > 1e-12, across / np.maximum(length, 1e-300), _any_perpendicular(either)
        )
        centre_distance[touching] = 1.0
    normal = gap / centre_distance[:, None]
    centre_distance[touching] = 0.0
    n = len(centre_distance)
    return PairDistances(
        centre_distance - radius_a - radius_b,
        ca + radius_a[:, None] * normal,
        cb - radius_b[:, None] * normal,
        normal,
        np.full(n, -1),
        np.full(n, -1),
        np.ones(n, dtype=bool),
        np.full(n, -1),
    )


def _arm_geoms(model: mujoco.MjModel, prefix: str) -> np.ndarray:
    """Collision geoms (contype or conaffinity set) on the bodies of the arm ``prefix``."""
    base = model.body(f"{prefix}base").id
    geoms = []
    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue  # visual only (the orange rings)
        if body == base or _descends_from(model, body, base):
            geoms.append(g)
    return np.array(geoms, dtype=int)


def _descends_from(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        body = model.body_parentid[body]
        if body == ancestor:
            return True
    return False


def _reach_radii(
    model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray, shoulder_body: int
) -> tuple[np.ndarray, np.ndarray]:
    """The arm's shoulder (world) and, per geom, a bound on |x − shoulder| over the geom's
    points at every joint configuration.

    The shoulder (joint 2's centre) lies on joint 1's axis, so it never moves, and a body
    above it (base, link 1, link 2) only turns about an axis through it: its points keep their
    distance to the shoulder, measured here. Deeper bodies: triangle inequality along the
    chain, |x − s| ≤ Σ |body offsets| + |geom offset| + the geom's bounding radius.
    """
    mujoco.mj_kinematics(model, data)
    shoulder = data.xpos[shoulder_body].copy()
    chain_bound: dict[int, float] = {shoulder_body: 0.0}

    def bound(body: int) -> float:
        if body not in chain_bound:
            parent = model.body_parentid[body]
            chain_bound[body] = bound(parent) + float(np.linalg.norm(model.body_pos[body]))
        return chain_bound[body]

    radii = np.empty(len(geoms))
    for i, g in enumerate(geoms):
        body = model.geom_bodyid[g]
        if body == shoulder_body or _descends_from(model, body, shoulder_body):
            radii[i] = bound(body) + np.linalg.norm(model.geom_pos[g]) + model.geom_rbound[g]
        else:  # turns about the vertical through the shoulder (or is fixed): exact
            radii[i] = np.linalg.norm(data.geom_xpos[g] - shoulder) + model.geom_rbound[g]
    return shoulder, radii


def _swept_spheres(kinds: np.ndarray, size: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per geom: the local axis (0, 1, 2) of a segment, its half length and a radius such that
    the swept sphere is the geom (sphere, capsule) or encloses it (cylinder, box)."""
    axis = np.full(len(kinds), 2)
    half = size[:, 1].copy()
    radius = size[:, 0].copy()
    sphere = kinds == _SPHERE
    half[sphere] = 0.0
    for i in np.flatnonzero(kinds == _BOX):
        # Along the box's longest axis, radius the half diagonal of the cross-section.
        axis[i] = int(np.argmax(size[i]))
        others = np.delete(size[i], axis[i])
        half[i], radius[i] = size[i, axis[i]], float(np.hypot(*others))
    return axis, half, radius


class _ArmGeoms:
    """One arm's collision geoms as swept spheres, with their broadphase radii."""

    def __init__(self, model: mujoco.MjModel, arm: Arm) -> None:
        self.ids = _arm_geoms(model, arm.prefix)
        kinds = model.geom_type[self.ids]
        for g, kind in zip(self.ids, kinds, strict=True):
            if kind not in (_SPHERE, _CAPSULE, _CYLINDER, _BOX):
                name = model.geom(g).name or f"geom {g}"
                raise ValueError(
                    f"{arm.prefix}: geom {name!r} has type {mujoco.mjtGeom(kind).name}; "
                    "arm-to-arm distances handle capsules, spheres, cylinders and boxes"
                )
        size = model.geom_size[self.ids]
        self.axis, self.half_length, self.radius = _swept_spheres(kinds, size)
        self.bounded = (kinds == _CYLINDER) | (kinds == _BOX)
        # Broadphase spheres about each geom's centre: one that encloses it (MuJoCo's rbound)
        # and one inside it (radius r of a sphere or capsule, min(r, h) of a cylinder, the
        # smallest half size of a box).
        self.outer = model.geom_rbound[self.ids].copy()
        self.inner = np.select(
            [kinds == _CYLINDER, kinds == _BOX],
            [np.minimum(size[:, 0], size[:, 1]), size.min(axis=1)],
            size[:, 0],
        )
        self.bodies = model.geom_bodyid[self.ids].copy()
        # Flat indices of each segment's axis, column ``axis`` of the row-major geom_xmat.
        self._axis_index = self.ids[:, None] * 9 + self.axis[:, None] + np.array([0, 3, 6])

    def segments(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World centres and segment ends of the swept spheres, each (G, 3)."""
        centre = data.geom_xpos[self.ids]
        half = self.half_length[:, None] * data.geom_xmat.ravel()[self._axis_index]
        return centre, centre - half, centre + half


class ArmArmGeometry:
    """The arm-to-arm geom pairs of a two-arm model and their exact distances."""

    def __init__(self, model: mujoco.MjModel, arms: Sequence[Arm]) -> None:
        if len(arms) != 2:
            raise ValueError(f"ArmArmGeometry needs exactly two arms, got {len(arms)}")
        self.model = model
        self._a, self._b = (_ArmGeoms(model, arm) for arm in arms)
        scratch = mujoco.MjData(model)
        (s_a, reach_a), (s_b, reach_b) = (
            _reach_radii(model, scratch, side.ids, model.body(f"{arm.prefix}link2").id)
            for arm, side in zip(arms, (self._a, self._b), strict=True)
        )
        reachable = (
            np.linalg.norm(s_a - s_b) - reach_a[:, None] - reach_b[None, :] < REACH_CULL_DISTANCE
        )
        self.n_candidate_pairs = reachable.size
        # Pairs are the reachable cells of the (arm 0 geom, arm 1 geom) grid, row-major.
        self._grid_a, self._grid_b = np.nonzero(reachable)
        self._cell = np.flatnonzero(reachable)
        self._pair_of_cell = np.full(reachable.size, -1)
        self._pair_of_cell[self._cell] = np.arange(len(self._cell))
        self.geom_a = self._a.ids[self._grid_a]
        self.geom_b = self._b.ids[self._grid_b]
        self.body_a = self._a.bodies[self._grid_a]
        self.body_b = self._b.bodies[self._grid_b]
        unreachable = np.where(reachable, 0.0, -np.inf)  # their gaps become +inf
        self._outer_sum = self._a.outer[:, None] + self._b.outer[None, :] + unreachable
        self._inner_sum = self._a.inner[:, None] + self._b.inner[None, :] + unreachable
        self._bounded_cell = (self._a.bounded[:, None] | self._b.bounded[None, :]).ravel()
        self._n_b = len(self._b.ids)
        # Each grid cell's two geom ids (`closest`'s loop reads them as plain ints).
        self._cell_geoms = np.stack(
            np.meshgrid(self._a.ids, self._b.ids, indexing="ij"), axis=-1
        ).reshape(-1, 2)
        self._fromto = np.zeros(6)
        self._dofs = [arm.dof_adr for arm in arms]
        self._jacp = np.zeros((3, model.nv))

    @property
    def n_pairs(self) -> int:
        return len(self.geom_a)

    def _centre_distances(self, data: mujoco.MjData) -> np.ndarray:
        """The (Ga, Gb) grid of distances between the geoms' centres."""
        gap = data.geom_xpos[self._b.ids][None, :, :] - data.geom_xpos[self._a.ids][:, None, :]
        return np.sqrt(np.einsum("ijk,ijk->ij", gap, gap))

    def _narrowphase(
        self, seg_a: tuple[np.ndarray, ...], seg_b: tuple[np.ndarray, ...], cells: np.ndarray
    ) -> PairDistances:
        """Closed-form distances of grid ``cells``; cylinders, boxes as enclosing capsules."""
        ia, ib = np.divmod(cells, self._n_b)
        result = segment_distances(
            seg_a[1][ia],
            seg_a[2][ia],
            self._a.radius[ia],
            seg_b[1][ib],
            seg_b[2][ib],
            self._b.radius[ib],
        )
        return result._replace(
            body_a=self._a.bodies[ia],
            body_b=self._b.bodies[ib],
            exact=~self._bounded_cell[cells],
            pair=self._pair_of_cell[cells],
        )

    def _exact(self, data: mujoco.MjData, cell: int, distmax: float) -> float:
        """MuJoCo's exact distance of grid ``cell`` (``distmax`` if farther); witnesses in
        ``self._fromto``."""
        ia, ib = divmod(int(cell), self._n_b)
        return mujoco.mj_geomDistance(
            self.model, data, self._a.ids[ia], self._b.ids[ib], distmax, self._fromto
        )

    def _store(self, result: PairDistances, row: int, distance: float) -> None:
        """Write ``distance`` and the witnesses of the last `_exact` call into ``result[row]``."""
        fromto = self._fromto
        step = fromto[3:] - fromto[:3]
        length = np.linalg.norm(step)
        if length > 1e-12:
            # MuJoCo's segment runs from geom a to geom b, from b into a when they overlap.
            result.normal[row] = np.copysign(1.0, distance) * step / length
        result.distance[row] = distance
        result.point_a[row] = fromto[:3]
        result.point_b[row] = fromto[3:]
        result.exact[row] = True

    def distances(self, data: mujoco.MjData, exact_within: float = EXACT_WITHIN) -> PairDistances:
        """Every pair of the list; exact wherever the distance is below ``exact_within`` (m).

        Pairs whose enclosing spheres are farther apart than ``exact_within`` hold that
        sphere gap instead (a lower bound, ``exact`` False), witnesses on the centre line.
        """
        seg_a, seg_b = self._a.segments(data), self._b.segments(data)
        gap = seg_b[0][None, :, :] - seg_a[0][:, None, :]
        length = np.sqrt(np.einsum("ijk,ijk->ij", gap, gap))
        lower = (length - self._outer_sum).ravel()[self._cell]
        centre_a, centre_b = seg_a[0][self._grid_a], seg_b[0][self._grid_b]
        normal = centre_b - centre_a
        normal /= np.maximum(np.sqrt((normal * normal).sum(1)), 1e-12)[:, None]
        result = PairDistances(
            lower,
            centre_a + self._a.outer[self._grid_a, None] * normal,
            centre_b - self._b.outer[self._grid_b, None] * normal,
            normal,
            self.body_a.copy(),
            self.body_b.copy(),
            np.zeros(self.n_pairs, dtype=bool),
            np.arange(self.n_pairs),
        )
        near = np.flatnonzero(lower < exact_within)
        close = self._narrowphase(seg_a, seg_b, self._cell[near])
        for field, values in zip(result, close, strict=True):
            field[near] = values
        for row in near[~close.exact & (close.distance < exact_within)]:
            distance = self._exact(data, self._cell[row], max(exact_within, 0.0) + 0.01)
            if distance < exact_within:
                self._store(result, row, distance)
            else:  # farther than asked: MuJoCo's value is a (tighter) lower bound
                result.distance[row] = max(result.distance[row], exact_within)
        return result

    def closest(self, data: mujoco.MjData) -> PairDistances:
        """The pair realising the exact minimum distance (arrays of length 1).

        Broadphase on the geoms' centres, then MuJoCo's exact distance for the candidates in
        increasing order of their lower bound, stopping once a bound cannot beat the best
        (ours: with a dozen candidates a call per pair is cheaper than the vectorised closed
        form, whose numpy overhead does not shrink with the pair count).
        """
        length = self._centre_distances(data)
        lower = (length - self._outer_sum).ravel()
        # Only pairs whose enclosing spheres are closer than the best inner-sphere gap can hold
        # the minimum.
        cells = np.flatnonzero(lower <= np.min(length - self._inner_sum))
        cells = cells[np.argsort(lower[cells])]
        # Plain floats and ints in the loop: it runs a few dozen times a step.
        model, fromto, geom_distance = self.model, self._fromto, mujoco.mj_geomDistance
        best, best_cell, witnesses = math.inf, -1, np.zeros(6)
        for cell, bound, (geom_a, geom_b) in zip(
            cells.tolist(), lower[cells].tolist(), self._cell_geoms[cells].tolist(), strict=True
        ):
            if bound >= best:
                break
            # distmax need only reach past the best so far; MuJoCo wants it positive.
            distance = geom_distance(model, data, geom_a, geom_b, max(best, 0.0) + 0.01, fromto)
            if distance < best:
                best, best_cell = distance, cell
                witnesses[:] = fromto
        ia, ib = divmod(best_cell, self._n_b)
        result = PairDistances(
            np.array([best]),
            witnesses[None, :3].copy(),
            witnesses[None, 3:].copy(),
            np.zeros((1, 3)),
            self._a.bodies[[ia]],
            self._b.bodies[[ib]],
            np.ones(1, dtype=bool),
            self._pair_of_cell[[best_cell]],
        )
        self._fromto[:] = witnesses
        self._store(result, 0, best)
        return result

    def minimum(self, data: mujoco.MjData) -> float:
        """Exact minimum signed distance between the arms (m)."""
        return float(self.closest(data).distance[0])

    def distance_jacobian(self, data: mujoco.MjData, pairs: PairDistances) -> np.ndarray:
        """(P, 14) rows ∂dᵢ/∂[q₀, q₁] = nᵢᵀ (J_b(p_b) − J_a(p_a)) at the witness points.

        For a pair of convex geoms with a unique closest pair of points this is the exact
        gradient of its distance (the witnesses slide on the surfaces, which does not change d
        to first order). Needs ``mj_comPos`` after ``mj_kinematics`` (MuJoCo's Jacobians).
        """
        n = len(pairs.distance)
        rows = np.zeros((n, 2, N_JOINTS))
        jac = self._jacp
        for i in range(n):
            for k, (point, body, sign) in enumerate(
                (
                    (pairs.point_a[i], pairs.body_a[i], -1.0),
                    (pairs.point_b[i], pairs.body_b[i], 1.0),
                )
            ):
                mujoco.mj_jac(self.model, data, jac, None, point, int(body))
                rows[i, k] = sign * pairs.normal[i] @ jac[:, self._dofs[k]]
        return rows.reshape(n, 2 * N_JOINTS)
