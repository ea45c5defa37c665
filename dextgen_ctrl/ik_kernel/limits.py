"""The IK's limits, compiled: inequalities on the displacement ``dq`` (mink's ``limits``).

:func:`configuration_limit` and :func:`velocity_limit` (mink's ``ConfigurationLimit`` and
``VelocityLimit``) make a box ``lb <= dq <= ub``. The table limit
(:class:`~dextgen_ctrl.controller.TableCollisionLimit`: mink's collision avoidance against the
table) gives rows ``G dq <= h`` in closed form, from the lowest point of each convex hand geom
(:func:`table_rows`); :func:`lowest` and :func:`geoms_near` say when it applies, and
:func:`normal_row` is the row of a point ``mj_geomDistance`` found.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_layout import layout

__all__ = ["TL", "configuration_limit", "geoms_near", "lowest", "lowest_point", "normal_row", "table_rows",
           "velocity_limit"]


@njit(cache=True, inline="always")
def configuration_limit(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, gain: float, lb: np.ndarray,
                        ub: np.ndarray) -> None:
    """mink's ``ConfigurationLimit`` at ``q`` as a box on ``dq``:
    ``lb = gain (lower - q)``, ``ub = gain (upper - q)``."""
    for a in range(q.shape[0]):
        ub[a] = gain * (upper[a] - q[a])
        lb[a] = gain * (lower[a] - q[a])


@njit(cache=True, inline="always")
def velocity_limit(step_max: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
    """mink's ``VelocityLimit`` ``|dq| <= step_max`` (``vmax dt``) intersected with the box
    ``lb``, ``ub`` (in place): ``ub = min(step_max, ub)``, ``lb = min(max(-step_max, lb), ub)``
    (where the two do not overlap, ``lb = ub``: the box is never empty)."""
    for a in range(step_max.shape[0]):
        u = min(step_max[a], ub[a])
        ub[a] = u
        lb[a] = min(max(-step_max[a], lb[a]), u)


@njit(cache=True)
def lowest(geom_xpos: np.ndarray, geoms: np.ndarray, offset: np.ndarray) -> float:
    """``min_k (z of geom geoms[k]) - offset[k]``: how high the lowest (bounding sphere of a) geom is."""
    m = math.inf
    for k in range(geoms.shape[0]):
        v = geom_xpos[geoms[k], 2] - offset[k]
        if v < m:
            m = v
    return m


@njit(cache=True)
def normal_row(fromto: np.ndarray, moving_first: bool, xanchor: np.ndarray, xaxis: np.ndarray,
               ancestor: np.ndarray, row: np.ndarray) -> None:
    """mink's contact normal Jacobian ``n^T (J2 - J1)`` (``n`` from point 1 to point 2 of
    ``fromto``, as ``mju_normalize3``: (1, 0, 0) when zero) for a pair of which one geom is
    static (the table): the point Jacobian of the moving one, point 1 if ``moving_first``, over
    the hinges (``xanchor``, ``xaxis``) that are its ancestors (``ancestor`` mask)."""
    nx, ny, nz = fromto[3] - fromto[0], fromto[4] - fromto[1], fromto[5] - fromto[2]
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn < 1e-15:
        nx, ny, nz = 1.0, 0.0, 0.0
    else:
        nx, ny, nz = nx / nn, ny / nn, nz / nn
    o = 0 if moving_first else 3
    sign = -1.0 if moving_first else 1.0
    for k in range(row.shape[0]):
        if not ancestor[k]:
            row[k] = 0.0
            continue
        ax, ay, az = xaxis[k, 0], xaxis[k, 1], xaxis[k, 2]
        rx = fromto[o] - xanchor[k, 0]
        ry = fromto[o + 1] - xanchor[k, 1]
        rz = fromto[o + 2] - xanchor[k, 2]
        row[k] = sign * (nx * (ay * rz - az * ry) + ny * (az * rx - ax * rz) + nz * (ax * ry - ay * rx))


#: MuJoCo geom types (``mjtGeom``) :func:`table_rows` knows the lowest point of.
_SPHERE, _CAPSULE, _CYLINDER, _BOX, _MESH = 2, 3, 5, 6, 7
#: The ``table`` parameters of :func:`table_rows`: top height, the top face's x and y extent,
#: thickness, detection distance, minimum distance, gain.
TL = layout("T", ["TOP", "XMIN", "XMAX", "YMIN", "YMAX", "THICKNESS", "DETECT", "MIN_DIST", "GAIN"])


@njit(cache=True)
def lowest_point(gtype: int, size: np.ndarray, pos: np.ndarray, mat: np.ndarray, verts: np.ndarray,
                 out: np.ndarray) -> bool:
    """The lowest point (world z) of a convex geom: type ``gtype`` (sphere, capsule, cylinder,
    box, mesh), ``size`` (MuJoCo's ``geom_size``), world pose ``pos``, ``mat`` (row-major 9,
    ``geom_xmat``), ``verts`` (a mesh's vertices in the geom frame). Where a whole edge or face
    is lowest (exactly level), one definite point of it: the vertex or the end on the ``+``
    side. False for other geom types."""
    if gtype == _SPHERE:
        out[0], out[1], out[2] = pos[0], pos[1], pos[2] - size[0]
        return True
    if gtype == _CAPSULE or gtype == _CYLINDER:
        ax, ay, az = mat[2], mat[5], mat[8]  # the geom's z axis in the world
        s = -size[1] if az > 0.0 else size[1]  # the lower end of the axis
        ex, ey, ez = pos[0] + s * ax, pos[1] + s * ay, pos[2] + s * az
        if gtype == _CAPSULE:
            out[0], out[1], out[2] = ex, ey, ez - size[0]
            return True
        # cylinder: from the lower end's centre, radius along the steepest descent in its disc
        ux, uy, uz = -az * ax, -az * ay, -az * az + 1.0  # (e_z - a_z a): z projected on the disc
        nu = math.sqrt(ux * ux + uy * uy + uz * uz)
        if nu > 1e-12:
            r = size[0] / nu
            ex, ey, ez = ex - r * ux, ey - r * uy, ez - r * uz
        out[0], out[1], out[2] = ex, ey, ez
        return True
    if gtype == _BOX:
        out[0], out[1], out[2] = pos[0], pos[1], pos[2]
        for k in range(3):  # column k of mat = the box's axis k in the world
            s = -size[k] if mat[6 + k] > 0.0 else size[k]
            out[0] += s * mat[k]
            out[1] += s * mat[3 + k]
            out[2] += s * mat[6 + k]
        return True
    if gtype == _MESH:
        best, arg = math.inf, 0
        for v in range(verts.shape[0]):
            z = mat[6] * verts[v, 0] + mat[7] * verts[v, 1] + mat[8] * verts[v, 2]
            if z < best:
                best, arg = z, v
        for i in range(3):
            out[i] = pos[i] + mat[3 * i] * verts[arg, 0] + mat[3 * i + 1] * verts[arg, 1] + mat[3 * i + 2] * verts[arg, 2]
        return True
    return False


@njit(cache=True)
def table_rows(geom_xpos: np.ndarray, geom_xmat: np.ndarray, geoms: np.ndarray, gtype: np.ndarray,
               gsize: np.ndarray, vert_adr: np.ndarray, vert_num: np.ndarray, mesh_vert: np.ndarray,
               table: np.ndarray, xanchor: np.ndarray, xaxis: np.ndarray, ancestor: np.ndarray,
               G: np.ndarray, h: np.ndarray) -> int:
    """The table-clearance rows ``G dq <= h`` of :class:`~dextgen_ctrl.controller.TableCollisionLimit`
    in closed form, for the hand geoms ``geoms`` against an axis-aligned table box (``table``:
    :data:`TL`: top height, the top face's x and y extent, thickness, detection distance,
    minimum distance, gain).

    A geom's distance to the table is the height of its lowest point (:func:`lowest_point`)
    above the top, which holds while that point lies over the top face (and not below the
    table's bottom face). A geom in the table
    (negative distance) is always sent up, out through the top: the IK model's fingers can sink
    centimetres into the table (they are posed from the simulation, the arm at ``q_des``, which
    leads the measured arm), and ``mj_geomDistance``'s shortest way out (mink's normal) is then
    down through the bottom face (the table is 5 cm thick), a row that would hold the hand in. Each geom closer than the detection distance gives the row
    ``-dz/dq`` of that point (the hinges ``xanchor``, ``xaxis`` that are its ancestors) and the
    bound ``gain max(d - d_min, 0)``: mink's contact-normal row (normal: the table's up axis).
    Returns the number of rows, or -1 when a geom is not of a known type or its lowest point is
    not over the top face (the caller then measures with ``mj_geomDistance``)."""
    p = np.empty(3)
    n = 0
    top = table[TL.TOP]
    for k in range(geoms.shape[0]):
        g = geoms[k]
        a, nv = vert_adr[k], vert_num[k]
        if not lowest_point(gtype[k], gsize[k], geom_xpos[g], geom_xmat[g], mesh_vert[a:a + nv], p):
            return -1
        d = p[2] - top
        if d >= table[TL.DETECT]:
            continue
        if not (table[TL.XMIN] < p[0] < table[TL.XMAX] and table[TL.YMIN] < p[1] < table[TL.YMAX]):
            return -1  # not over the top face
        if d < -table[TL.THICKNESS]:
            return -1  # below the table's bottom face
        for j in range(xaxis.shape[0]):
            if not ancestor[k, j]:
                G[n, j] = 0.0
                continue
            # z velocity of p per unit rate of hinge j: (axis x (p - anchor))_z
            G[n, j] = -(xaxis[j, 0] * (p[1] - xanchor[j, 1]) - xaxis[j, 1] * (p[0] - xanchor[j, 0]))
        h[n] = table[TL.GAIN] * max(d - table[TL.MIN_DIST], 0.0)
        n += 1
    return n


@njit(cache=True)
def geoms_near(geom_xpos: np.ndarray, geom_xmat: np.ndarray, geoms: np.ndarray, rbound: np.ndarray,
               gtype: np.ndarray, gsize: np.ndarray, vert_adr: np.ndarray, vert_num: np.ndarray,
               mesh_vert: np.ndarray, top: float, detect: float) -> bool:
    """Whether the lowest point (:func:`lowest_point`) of a geom ``geoms[k]`` is less than
    ``detect`` above the table top ``top``; the bounding spheres (``rbound``) cull first, and a
    geom of an unknown type counts as near. The controller's exact test for the arm links (their
    bounding spheres are large: a sphere test alone would take the table path far too often)."""
    p = np.empty(3)
    for k in range(geoms.shape[0]):
        g = geoms[k]
        if geom_xpos[g, 2] - rbound[k] >= top + detect:
            continue
        a, nv = vert_adr[k], vert_num[k]
        if not lowest_point(gtype[k], gsize[k], geom_xpos[g], geom_xmat[g], mesh_vert[a:a + nv], p):
            return True
        if p[2] - top < detect:
            return True
    return False
