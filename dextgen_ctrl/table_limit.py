"""The table-clearance limit: the hand and the arm links keep clear of the table top.

The one owner of the limit for both controllers: which geoms take part
(:func:`table_limit_geoms`: the hand's collision geoms and the arm links from
:data:`TABLE_CLEAR_FROM`), the compiled rows' table block (:func:`table_box`,
:func:`limit_block`, :data:`TABLE_GAIN`), the mink limit :class:`TableCollisionLimit` with its
broadphase for the compiled period (:func:`_table_broadphase`), and the broadphase of geoms
posed on frames (:func:`_near_geoms`) that the Pink controller's
:class:`~dextgen_ctrl.pink_controller.TableClearanceLimit` runs on Pinocchio's frames. The rows
themselves are :func:`.ik_kernel.table_rows`.
"""

from __future__ import annotations

from typing import NamedTuple

import mink
import mujoco
import numpy as np
from numba import njit

from . import ik_kernel as _k
from .controller_params import ControllerParams
from .scene import HAND_PREFIX

__all__ = ["TABLE_CLEAR_FROM", "TABLE_GAIN", "TableCollisionLimit", "limit_block", "table_box", "table_limit_geoms"]

#: The table limit keeps every collision geom of this body's subtree clear of the table (the
#: arm links from the second, the mounts and the hand); links 0 and 1 turn about the vertical
#: base axis: their height never changes.
TABLE_CLEAR_FROM = "panda_link2"
#: Per solve a geom approaches the table by at most this share of its free distance (both controllers).
TABLE_GAIN = 0.85


class _TableGeoms(NamedTuple):
    """The compiled period's table broadphase (:func:`.ik_kernel.control_period`): the hand
    geoms by their bounding spheres (also the finger sync's test), the arm links by their exact
    lowest points (:func:`.ik_kernel.geoms_near`)."""

    hand_geoms: np.ndarray  #: the table limit's hand geoms
    hand_rbound: np.ndarray  #: their bounding-sphere radii
    hand_lowest: np.ndarray  #: radius + detection distance
    arm_i: np.ndarray  #: per arm geom: id, type, first mesh vertex, vertex count
    arm_f: np.ndarray  #: per arm geom: bounding radius, size (3)
    arm_vert: np.ndarray  #: the mesh vertices the arm geoms index


class TableCollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's collision avoidance between the hand geoms and the table, made cheap.

    Differences from :class:`mink.CollisionAvoidanceLimit` (its rows are tested equal):

    * broadphase: a hand geom takes part only if its bounding sphere reaches below the table
      top + ``collision_detection_distance`` (one compiled pass over the geom heights,
      :func:`.ik_kernel.lowest`; mink's sphere test never culls anything against the large
      table box); when none does, the limit is inactive;
    * the distance of a hand geom to the table is the height of its lowest point over the
      table top, and its row mink's contact normal Jacobian at that point, in closed form
      (:func:`.ik_kernel.table_rows`: one compiled call for all geoms); only where that does
      not hold (a lowest point not over the top face) ``mj_geomDistance`` measures, as mink
      does, and the row comes from the hinges' anchors and axes (:func:`.ik_kernel.normal_row`).
      The model must have hinge joints only (the IK model). Two departures from mink, both
      where its rows are ambiguous or wrong: where a whole face or edge of a geom is level, the
      witness point may be another point of it than ``mj_geomDistance``'s (the distance is the
      same); a geom inside the table is always sent up through the top face (mink's shortest
      way out can be down through the bottom face: see :func:`.ik_kernel.table_rows`);
    * the bound is on the displacement (the QP variable of :func:`mink.solve_ik` is
      ``dq = v dt``): ``-n^T J dq <= gain (d - d_min)``, so a geom never approaches the table
      by more than ``gain`` times its free distance per solve (mink divides by ``dt``).
    """

    def __init__(self, model: mujoco.MjModel, hand_geoms: list[int], table: str = "table",
                 gain: float = TABLE_GAIN, minimum_distance_from_collisions: float = 0.003,
                 collision_detection_distance: float = 0.03) -> None:
        table_id = model.geom(table).id
        super().__init__(model, [(hand_geoms, [table_id])], gain=gain,
                         minimum_distance_from_collisions=minimum_distance_from_collisions,
                         collision_detection_distance=collision_detection_distance)
        if model.njnt != model.nv or np.any(model.jnt_type != mujoco.mjtJoint.mjJNT_HINGE):
            raise NotImplementedError("TableCollisionLimit needs a model with hinge joints only")
        pairs = np.array(self.geom_id_pairs, dtype=int).reshape(-1, 2)
        self._g1, self._g2 = pairs[:, 0], pairs[:, 1]
        self._hand_first = self._g1 != table_id  # the moving geom is geom 1 of the pair
        self._hand = np.where(self._hand_first, self._g1, self._g2).astype(np.int64)
        self._rbound = model.geom_rbound[self._hand].copy()
        self._lowest = self._rbound + collision_detection_distance
        self._table_top = float(model.geom_pos[table_id, 2] + model.geom_size[table_id, 2])
        # which hinges move each hand geom (its body's ancestors)
        self._ancestor = np.zeros((len(self._hand), model.nv), dtype=np.bool_)
        for i, g in enumerate(self._hand):
            b = int(model.geom_bodyid[g])
            while b > 0:
                self._ancestor[i, model.jnt_bodyid == b] = True
                b = int(model.body_parentid[b])
        # closed-form rows (ik_kernel.table_rows): geom shapes, mesh vertices, the table's top face
        self._gtype = model.geom_type[self._hand].astype(np.int64)
        self._gsize = model.geom_size[self._hand].copy()
        mesh = np.where(self._gtype == int(mujoco.mjtGeom.mjGEOM_MESH), model.geom_dataid[self._hand], -1)
        verts = [model.mesh_vert[model.mesh_vertadr[i]:model.mesh_vertadr[i] + model.mesh_vertnum[i]]
                 for i in mesh if i >= 0]
        self._mesh_vert = np.concatenate(verts).astype(np.float64) if verts else np.zeros((0, 3))
        nums = np.array([model.mesh_vertnum[i] if i >= 0 else 0 for i in mesh], dtype=np.int64)
        self._vert_num = nums
        self._vert_adr = np.concatenate([[0], np.cumsum(nums)[:-1]]).astype(np.int64)
        self._table = limit_block(table_box(model, table_id), collision_detection_distance,
                                  minimum_distance_from_collisions, gain)
        # closed form only for a box table in the world body, axis-aligned
        self._closed_form = (int(model.geom_type[table_id]) == int(mujoco.mjtGeom.mjGEOM_BOX)
                             and int(model.geom_bodyid[table_id]) == 0
                             and np.allclose(model.geom_quat[table_id], [1.0, 0.0, 0.0, 0.0]))
        self._G = np.zeros((len(self._hand), model.nv))
        self._h = np.zeros(len(self._hand))
        self._witness = np.empty(6)  # mj_geomDistance's fromto (our own: not mink's private buffer)

    @property
    def table_top(self) -> float:
        """Height of the table's top face (m)."""
        return self._table_top

    @property
    def n_geoms(self) -> int:
        """How many geoms the limit keeps off the table (hand and arm links): its most rows."""
        return len(self._hand)

    def rows(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The first ``n`` rows ``(G, h)`` that :meth:`closed_form_rows` wrote (views)."""
        return self._G[:n], self._h[:n]

    def kernel_geoms(self) -> _TableGeoms:
        """The geoms split into the hand's (bodies named ``hand/...``) and the arm links', in the
        compiled period's form (:func:`.ik_kernel.control_period`)."""
        ik = self.model
        is_hand = np.array([ik.body(ik.geom_bodyid[g]).name.startswith(HAND_PREFIX) for g in self._hand], dtype=bool)
        hand = (np.ascontiguousarray(self._hand[is_hand]), np.ascontiguousarray(self._rbound[is_hand]),
                np.ascontiguousarray(self._lowest[is_hand]))
        arm = ~is_hand
        if not arm.any():
            return _TableGeoms(*hand, np.zeros((0, 4), np.int64), np.zeros((0, 4)), np.zeros((0, 3)))
        arm_i = np.stack([self._hand[arm], self._gtype[arm], self._vert_adr[arm], self._vert_num[arm]], axis=1)
        arm_f = np.column_stack([self._rbound[arm], self._gsize[arm]])
        return _TableGeoms(*hand, np.ascontiguousarray(arm_i.astype(np.int64)), np.ascontiguousarray(arm_f),
                           self._mesh_vert)

    def near(self, data: mujoco.MjData, height: float) -> bool:
        """Whether a hand geom's bounding sphere is less than ``height`` above the table."""
        return _k.lowest(data.geom_xpos, self._hand, self._rbound) < self._table_top + height

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> mink.Constraint:
        del dt  # the bound is on the displacement
        data = configuration.data
        if _k.lowest(data.geom_xpos, self._hand, self._lowest) >= self._table_top:
            return mink.Constraint()
        n = self.closed_form_rows(data)
        if n >= 0:
            return mink.Constraint(G=self._G[:n].copy(), h=self._h[:n].copy()) if n else mink.Constraint()
        return self.measured_rows(data)

    def closed_form_rows(self, data: mujoco.MjData) -> int:
        """:func:`.ik_kernel.table_rows` into ``self._G``, ``self._h``: the number of rows, or
        -1 where the closed form does not hold (then use :meth:`measured_rows`)."""
        if not self._closed_form:
            return -1
        return _k.table_rows(data.geom_xpos, data.geom_xmat, self._hand, self._gtype, self._gsize, self._vert_adr,
                             self._vert_num, self._mesh_vert, self._table, data.xanchor, data.xaxis,
                             self._ancestor, self._G, self._h)

    def measured_rows(self, data: mujoco.MjData) -> mink.Constraint:
        """The rows from ``mj_geomDistance`` (mink's way), for every geom the broadphase keeps."""
        top = self._table_top
        z = data.geom_xpos[self._hand, 2] - self._lowest
        rows, bounds = [], []
        for idx in np.flatnonzero(z < top):
            g1, g2 = int(self._g1[idx]), int(self._g2[idx])
            dist = mujoco.mj_geomDistance(self.model, data, g1, g2, self.collision_detection_distance,
                                          self._witness)
            if dist >= self.collision_detection_distance:
                continue
            row = np.empty(self.model.nv)
            _k.normal_row(self._witness, bool(self._hand_first[idx]), data.xanchor, data.xaxis,
                          self._ancestor[idx], row)
            rows.append(-row if dist >= 0 else row)
            bounds.append(self.gain * max(dist - self.minimum_distance_from_collisions, 0.0))
        if not rows:
            return mink.Constraint()
        return mink.Constraint(G=np.array(rows), h=np.array(bounds))


def _make_table_limit(ik: mujoco.MjModel, p: ControllerParams) -> TableCollisionLimit | None:
    """The table limit on the IK model (``None`` without ``collision_avoidance``): the hand's
    collision geoms and those of the arm links that can swing down to the table."""
    if not p.collision_avoidance:
        return None
    return TableCollisionLimit(ik, table_limit_geoms(ik), minimum_distance_from_collisions=p.table_clearance,
                               collision_detection_distance=p.collision_detection_distance)


def table_limit_geoms(ik: mujoco.MjModel) -> list[int]:
    """The geoms the table limit keeps clear, the hand's collision geoms first, then those of
    the arm links from :data:`TABLE_CLEAR_FROM` (ids in the IK model, ascending in each part)."""
    hand_geoms = [g for g in range(ik.ngeom) if ik.geom_contype[g] != 0
                  and ik.body(ik.geom_bodyid[g]).name.startswith(HAND_PREFIX)]
    # The arm links keep clear of the table too: far or absurd targets fold the arm onto the
    # table, and the contact (kN against the stiff servos) can push a joint past its limit
    # (tests/test_joint_limits.py).
    moving = _subtree(ik, ik.body(TABLE_CLEAR_FROM).id)
    arm_geoms = [g for g in range(ik.ngeom) if ik.geom_contype[g] != 0 and g not in hand_geoms
                 and int(ik.geom_bodyid[g]) in moving]
    return hand_geoms + arm_geoms


def table_box(model: mujoco.MjModel, table_id: int) -> np.ndarray:
    """The table block of :func:`.ik_kernel.table_rows` (:data:`.ik_kernel.TL`) with the top
    face and the extent of box geom ``table_id``; :func:`limit_block` adds the limit's numbers."""
    pos, size = model.geom_pos[table_id], model.geom_size[table_id]
    return _k.TL.fill(np.zeros(_k.TL.SIZE), TOP=pos[2] + size[2], XMIN=pos[0] - size[0], XMAX=pos[0] + size[0],
                      YMIN=pos[1] - size[1], YMAX=pos[1] + size[1], THICKNESS=2.0 * size[2])


def limit_block(box: np.ndarray, detection_distance: float, minimum_distance: float, gain: float) -> np.ndarray:
    """A copy of the table block ``box`` (top and extent) with the limit's detection distance,
    minimum distance and gain: what :func:`.ik_kernel.table_rows` reads, for either controller."""
    block = box.copy()
    block[_k.TL.DETECT], block[_k.TL.MIN_DIST], block[_k.TL.GAIN] = detection_distance, minimum_distance, gain
    return block


def _table_broadphase(tl: TableCollisionLimit | None) -> _TableGeoms:
    """The table limit's geoms for the compiled period (empty without a limit)."""
    if tl is None:
        no_dq = np.zeros(0)
        return _TableGeoms(np.zeros(0, dtype=np.int64), no_dq, no_dq, np.zeros((0, 4), np.int64),
                           np.zeros((0, 4)), np.zeros((0, 3)))
    return tl.kernel_geoms()


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    """The ids of body ``root`` and of all its descendants."""
    out = {root}
    for b in range(root + 1, model.nbody):  # (MuJoCo numbers a parent before its children)
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


@njit(cache=True)
def _near_geoms(fpose: np.ndarray, geom_row: np.ndarray, gpos: np.ndarray, grot: np.ndarray, rbound: np.ndarray,
                limit: float, xpos: np.ndarray, xmat: np.ndarray, sel: np.ndarray) -> int:
    """World poses (``xpos``, row-major ``xmat``) of the geoms whose frame pose is given (row
    ``geom_row[k]`` of ``fpose``; NaN: the frame is far from the table) and whose bounding sphere
    reaches below ``limit``; their indices into ``sel``. Returns how many."""
    n = 0
    for k in range(geom_row.shape[0]):
        r = geom_row[k]
        if fpose[r, 0] != fpose[r, 0]:
            continue
        for i in range(3):
            xpos[k, i] = fpose[r, 9 + i] + (fpose[r, 3 * i] * gpos[k, 0] + fpose[r, 3 * i + 1] * gpos[k, 1]
                                            + fpose[r, 3 * i + 2] * gpos[k, 2])
        if xpos[k, 2] - rbound[k] >= limit:
            continue
        for i in range(3):
            for j in range(3):
                xmat[k, 3 * i + j] = (fpose[r, 3 * i] * grot[k, 0, j] + fpose[r, 3 * i + 1] * grot[k, 1, j]
                                      + fpose[r, 3 * i + 2] * grot[k, 2, j])
        sel[n] = k
        n += 1
    return n
