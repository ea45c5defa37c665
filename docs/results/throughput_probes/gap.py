import sys; sys.path.insert(0, str(__import__('pathlib').Path(__file__).resolve().parents[3]))
import numpy as np, mujoco
from policies.rollout import make_env
env = make_env("DextGen/ParallelJawCylinder-v2"); u = env.unwrapped
env.reset(seed=0)
m, d = u.model, u.data
a = np.zeros(env.action_space.shape); a[-1] = 1.0  # hand open?
for _ in range(10): env.step(a)
l, r = d.site("hand/left_tip").xpos, d.site("hand/right_tip").xpos
print("tip sites distance", np.linalg.norm(l - r))
# finger geoms: inner faces
for g in range(m.ngeom):
    b = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g])
    if b and "finger" in b:
        print(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g), m.geom_type[g], m.geom_size[g].round(4), d.geom_xpos[g].round(4))
print("finger qpos", [d.joint(j).qpos for j in range(m.njnt) if 'finger' in (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or '')])
print("object size", m.geom("object_geom").size)
