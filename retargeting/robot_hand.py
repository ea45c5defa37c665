"""A robot hand seen by both MuJoCo and Pinocchio, from one MJCF description.

MuJoCo is the reference (it is what the simulator runs); Pinocchio gives fast kinematics and
analytic frame Jacobians for the IK. The class takes care of three things:

* the Pinocchio model is built from the same MJCF text with ``pinocchio.buildModelFromMJCF`` and
  its root placement is corrected from MuJoCo (Pinocchio 4.1 ignores the pose of a fixed root
  body), then checked against MuJoCo forward kinematics;
* joint couplings are read from the compiled ``MjModel`` by
  :func:`dextgen_ctrl.hand_maps.hand_couplings` (joint equality constraints with their
  ``polycoef``, and two-joint fixed tendons whose length range is nearly a point, e.g. the
  ShadowHand's ``T_FFJ1c``). The IK works over the *independent* coordinates ``z`` and maps them
  to the full configuration with ``q = q_offset + B @ z``;
* the map from joints to the env's normalised actuator commands (-1 = lower, +1 = upper
  ``ctrlrange``, :class:`dextgen_ctrl.hand_maps.ActuatorMap`): the command of a servo actuator
  is the control at which it is in equilibrium at that configuration, computed from MuJoCo's
  ``actuator_length``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from dextgen_ctrl.hand_maps import ActuatorMap, hand_couplings
from dextgen_ctrl.pin_model import mj_pose, model_from_mjcf
from retargeting.hand_source import hand_mjcf



@dataclass(frozen=True)
class Coupling:
    """``q[dependent] = offset + ratio * q[master]`` (``master=None``: locked at ``offset``)."""

    dependent: str
    master: str | None
    ratio: float
    offset: float
    source: str


def _short(name: str) -> str:
    """Name without a ``prefix:`` or ``prefix/`` namespace."""
    return name.replace("/", ":").rsplit(":", 1)[-1]


class RobotHand:
    """Kinematics, couplings and actuator map of one robot hand.

    Args:
        mjcf: MJCF text of the hand alone (or a path to an ``.xml`` file).
        name: the hand's name (``shadow``, ``barrett``, ``parallel_jaw``...).
    """

    def __init__(self, mjcf: str, name: str = "hand") -> None:
        self.name = name
        if not mjcf.lstrip().startswith("<") and os.path.isfile(mjcf):
            with open(mjcf, encoding="utf-8") as f:
                mjcf = f.read()
        self.mjcf = mjcf
        self.mj_model = mujoco.MjModel.from_xml_string(mjcf)
        self.mj_data = mujoco.MjData(self.mj_model)
        m = self.mj_model
        bad = [i for i in range(m.njnt) if int(m.jnt_type[i]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))]
        if bad:
            raise ValueError(f"hand {name!r}: only hinge and slide joints are supported, got joint {m.joint(bad[0]).name!r}")
        self.model = self._build_pinocchio(mjcf)
        self.data = self.model.createData()
        if self.model.nq != m.nq:
            raise ValueError(f"hand {name!r}: Pinocchio has {self.model.nq} coordinates, MuJoCo {m.nq}")
        # joint bookkeeping, in Pinocchio's q order
        self.joint_names: list[str] = []
        self._mj_qadr = np.zeros(self.model.nq, dtype=int)
        for jid in range(1, self.model.njoints):
            jname = self.model.names[jid]
            idx_q = self.model.joints[jid].idx_q
            self.joint_names.append(jname)
            self._mj_qadr[idx_q] = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jname)]
        self.q_lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.q_upper = np.array(self.model.upperPositionLimit, dtype=float)
        for i in range(self.model.nq):  # limits from MuJoCo (jnt_range when limited)
            j = int(np.nonzero(m.jnt_qposadr == self._mj_qadr[i])[0][0])
            if m.jnt_limited[j]:
                self.q_lower[i], self.q_upper[i] = m.jnt_range[j]
            else:
                self.q_lower[i], self.q_upper[i] = -np.pi, np.pi
        self.couplings = self._read_couplings()
        self._build_coordinate_map()
        self._check_actuators()
        self.actuator_names = [m.actuator(i).name for i in range(m.nu)]
        #: the env's per-actuator hand command (-1 = lower, +1 = upper ctrl limit)
        self.command_map = ActuatorMap.per_actuator(m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1])
        self._fit_actuator_map()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_hand(cls, hand: str) -> RobotHand:
        """The hand the simulator uses (``dextgen_ctrl.scene.hand_xml``)."""
        return cls(hand_mjcf(hand), name=hand)

    def _build_pinocchio(self, mjcf: str) -> pin.Model:
        return model_from_mjcf(mjcf, self.mj_model, self.mj_data)

    def _mj_pose(self, kind: str, name: str) -> pin.SE3 | None:
        return mj_pose(self.mj_model, self.mj_data, kind, name)

    def _read_couplings(self) -> list[Coupling]:
        """The hand's couplings (:func:`dextgen_ctrl.hand_maps.hand_couplings`, the one reader)
        in dependent-master form: a joint equality must be linear; a tendon ``ca qa + cb qb``
        held at the middle of its range makes the joint that is not actuated the dependent."""
        m = self.mj_model
        actuated = {m.joint(m.actuator_trnid[a, 0]).name for a in range(m.nu)
                    if int(m.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)}
        out: list[Coupling] = []
        for c in hand_couplings(m, prefix=""):
            if c.kind == "joint":
                coef = np.asarray(c.coefficients)
                if np.any(np.abs(coef[2:]) > 1e-12):
                    raise ValueError(f"hand {self.name!r}: equality {c.name} is not linear (polycoef {coef.tolist()})")
                a1 = m.qpos0[m.jnt_qposadr[m.joint(c.joints[0]).id]]
                if not c.joints[1]:
                    out.append(Coupling(c.joints[0], None, 0.0, float(a1 + coef[0]), f"equality {c.name}"))
                    continue
                a2 = m.qpos0[m.jnt_qposadr[m.joint(c.joints[1]).id]]
                out.append(Coupling(c.joints[0], c.joints[1], float(coef[1]), float(a1 + coef[0] - coef[1] * a2),
                                    f"equality {c.name}"))
                continue
            if len(c.joints) != 2:
                raise ValueError(f"hand {self.name!r}: tendon {c.name} couples {len(c.joints)} joints (2 supported)")
            (ja, jb), (ca, cb) = c.joints, c.coefficients
            mid = 0.5 * (c.range[0] + c.range[1])
            # ca*qa + cb*qb = mid; the actuated joint is the master
            if ja in actuated and jb not in actuated:
                ja, jb, ca, cb = jb, ja, cb, ca
            out.append(Coupling(ja, jb, -cb / ca, mid / ca, f"tendon {c.name}"))
        return out

    def _build_coordinate_map(self) -> None:
        nq = self.model.nq
        index = {n: i for i, n in enumerate(self.joint_names)}
        deps = {c.dependent: c for c in self.couplings}

        def expr(name: str, depth: int = 0) -> tuple[float, dict[str, float]]:
            if depth > nq:
                raise ValueError(f"hand {self.name!r}: circular joint couplings around {name!r}")
            c = deps.get(name)
            if c is None:
                return 0.0, {name: 1.0}
            if c.master is None:
                return c.offset, {}
            off, terms = expr(c.master, depth + 1)
            return c.offset + c.ratio * off, {k: c.ratio * v for k, v in terms.items()}

        self.z_names = [n for n in self.joint_names if n not in deps]
        zi = {n: k for k, n in enumerate(self.z_names)}
        self.B = np.zeros((nq, len(self.z_names)))
        self.q_offset = np.zeros(nq)
        for n in self.joint_names:
            off, terms = expr(n)
            self.q_offset[index[n]] = off
            for k, v in terms.items():
                self.B[index[n], zi[k]] = v
        # bounds of z: own limits intersected with the dependents' limits mapped back
        lo = np.array([self.q_lower[index[n]] for n in self.z_names])
        hi = np.array([self.q_upper[index[n]] for n in self.z_names])
        for i in range(nq):
            nz = np.nonzero(self.B[i])[0]
            if len(nz) != 1:
                continue
            k, r = nz[0], self.B[i, nz[0]]
            a = (self.q_lower[i] - self.q_offset[i]) / r
            b = (self.q_upper[i] - self.q_offset[i]) / r
            lo[k], hi[k] = max(lo[k], min(a, b)), min(hi[k], max(a, b))
        if np.any(lo > hi):
            bad = self.z_names[int(np.argmax(lo > hi))]
            raise ValueError(f"hand {self.name!r}: couplings leave no feasible range for {bad!r}")
        self.z_lower, self.z_upper = lo, hi
        self._z_index = np.array([index[n] for n in self.z_names])

    def _check_actuators(self) -> None:
        m = self.mj_model
        for a in range(m.nu):
            name = m.actuator(a).name
            if not m.actuator_ctrllimited[a]:
                raise ValueError(f"hand {self.name!r}: actuator {name!r} has no ctrlrange, cannot normalise")
            servo = (
                int(m.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
                and int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_AFFINE)
                and m.actuator_biasprm[a, 1] != 0.0
                and m.actuator_gainprm[a, 0] != 0.0
            )
            if not servo:
                raise ValueError(f"hand {self.name!r}: actuator {name!r} is not a position servo (fixed gain, affine bias)")

    def _fit_actuator_map(self) -> None:
        """Actuator commands are affine in ``z`` for joint/fixed-tendon transmissions: fit once."""
        z0 = self.z_ref
        c0 = self.actuator_ctrl(self.q_from_z(z0))
        M = np.zeros((self.mj_model.nu, self.nz))
        for k in range(self.nz):
            dz = np.zeros(self.nz)
            dz[k] = 1e-3
            M[:, k] = (self.actuator_ctrl(self.q_from_z(z0 + dz)) - c0) / 1e-3
        self._ctrl_z0, self._ctrl_c0, self._ctrl_M = z0, c0, M

    # ------------------------------------------------------------------ coordinates
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nz(self) -> int:
        return len(self.z_names)

    @property
    def nu(self) -> int:
        return self.mj_model.nu

    @property
    def z_ref(self) -> np.ndarray:
        """Reference (neutral) independent coordinates: zero clipped into the bounds."""
        return np.clip(np.zeros(self.nz), self.z_lower, self.z_upper)

    def q_from_z(self, z: np.ndarray) -> np.ndarray:
        return self.q_offset + self.B @ np.asarray(z, dtype=float)

    def z_from_q(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(q, dtype=float)[self._z_index]

    def random_z(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        size = (self.nz,) if n is None else (n, self.nz)
        return rng.uniform(self.z_lower, self.z_upper, size=size)

    def mj_qpos(self, q: np.ndarray) -> np.ndarray:
        qpos = np.zeros(self.mj_model.nq)
        qpos[self._mj_qadr] = q
        return qpos

    # ------------------------------------------------------------------ frames
    def frame_id(self, name: str) -> int:
        """Pinocchio frame id of a body or site, by exact name or by name without its prefix."""
        frames = [(i, f.name) for i, f in enumerate(self.model.frames) if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
        hits = [i for i, n in frames if n == name] or [i for i, n in frames if _short(n) == _short(name)]
        if len(hits) == 2 and self.model.frames[hits[0]].type != self.model.frames[hits[1]].type:
            hits = [h for h in hits if self.model.frames[h].type == pin.FrameType.OP_FRAME]  # site wins
        if len(hits) != 1:
            raise KeyError(f"hand {self.name!r}: {'no' if not hits else 'several'} body or site named like {name!r}")
        return hits[0]

    def has_frame(self, name: str) -> bool:
        try:
            self.frame_id(name)
            return True
        except KeyError:
            return False

    def frame_positions(self, q: np.ndarray, frame_ids: list[int]) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array([self.data.oMf[f].translation for f in frame_ids])

    def point_reader(self, frame_ids: list[int]):
        """A fast ``q -> (L, 3)`` positions function for these frames, read from MuJoCo's
        forward kinematics in one vectorised call (equal to Pinocchio's, see :meth:`fk_error`).
        It uses a private ``MjData``."""
        m = self.mj_model
        d = mujoco.MjData(m)
        rows_b, ids_b, rows_s, ids_s = [], [], [], []
        for r, f in enumerate(frame_ids):
            fr = self.model.frames[f]
            if fr.type == pin.FrameType.BODY:
                rows_b.append(r)
                ids_b.append(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, fr.name))
            else:
                rows_s.append(r)
                ids_s.append(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, fr.name))
        if min(ids_b + ids_s, default=0) < 0:
            raise KeyError(f"hand {self.name!r}: a frame has no MuJoCo body or site of the same name")
        rows_b, ids_b, rows_s, ids_s = map(np.array, (rows_b, ids_b, rows_s, ids_s))
        adr = self._mj_qadr
        out = np.zeros((len(frame_ids), 3))

        def read(q: np.ndarray) -> np.ndarray:
            d.qpos[adr] = q
            mujoco.mj_kinematics(m, d)
            if len(rows_b):
                out[rows_b] = d.xpos[ids_b]
            if len(rows_s):
                out[rows_s] = d.site_xpos[ids_s]
            return out.copy()

        return read

    def mujoco_frame_positions(self, q: np.ndarray, frame_ids: list[int]) -> np.ndarray:
        """The same positions from MuJoCo (for checks)."""
        m, d = self.mj_model, self.mj_data
        d.qpos[:] = self.mj_qpos(q)
        mujoco.mj_kinematics(m, d)
        out = []
        for f in frame_ids:
            fr = self.model.frames[f]
            kind = "body" if fr.type == pin.FrameType.BODY else "site"
            out.append(self._mj_pose(kind, fr.name).translation)
        return np.array(out)

    # ------------------------------------------------------------------ actuators
    def actuator_ctrl(self, q: np.ndarray) -> np.ndarray:
        """Control of each actuator that holds the hand at ``q`` (MuJoCo ``actuator_length``)."""
        m, d = self.mj_model, self.mj_data
        d.qpos[:] = self.mj_qpos(q)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        mujoco.mj_transmission(m, d)
        length = d.actuator_length
        return -(m.actuator_biasprm[:, 0] + m.actuator_biasprm[:, 1] * length) / m.actuator_gainprm[:, 0]

    def normalise_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """Normalised commands of ctrl values (not clipped): the env's hand command map."""
        return self.command_map.from_ctrl(ctrl)

    def denormalise_ctrl(self, u: np.ndarray) -> np.ndarray:
        """ctrl values of normalised commands (not clipped)."""
        return self.command_map.to_ctrl(u, clip=False)

    def actuator_commands(self, q: np.ndarray) -> np.ndarray:
        """Env hand action in [-1, 1] (clipped) that commands configuration ``q``."""
        return np.clip(self.normalise_ctrl(self.actuator_ctrl(q)), -1.0, 1.0)

    def q_from_commands(self, u: np.ndarray) -> np.ndarray:
        """Configuration a normalised command drives to (least squares over ``z``, in bounds)."""
        ctrl = self.denormalise_ctrl(np.clip(u, -1.0, 1.0))
        dz = np.linalg.lstsq(self._ctrl_M, ctrl - self._ctrl_c0, rcond=None)[0]
        return self.q_from_z(np.clip(self._ctrl_z0 + dz, self.z_lower, self.z_upper))

    # ------------------------------------------------------------------ checks
    def fk_error(self, q: np.ndarray) -> float:
        """Largest distance between Pinocchio and MuJoCo body/site positions at ``q`` (m)."""
        ids = [i for i, f in enumerate(self.model.frames) if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)]
        ids = [i for i in ids if self._mj_pose("body" if self.model.frames[i].type == pin.FrameType.BODY else "site", self.model.frames[i].name) is not None]
        a = self.frame_positions(q, ids)
        b = self.mujoco_frame_positions(q, ids)
        return float(np.max(np.linalg.norm(a - b, axis=1)))
