"""DextGen's benchmarks, apart from the library: each module times one part and returns a JSON-ready dict.

They import the library packages (``dextgen_ctrl``, ``policies``, ``retargeting``); no library
module imports them. The ``dextgen bench ...`` and ``dextgen-retarget bench`` commands run them:

* :mod:`benchmarks.physics` — raw ``mj_step`` rate of a scene (``dextgen bench physics``)
* :mod:`benchmarks.ik` — the palm-pose controller with physics (``dextgen bench ik``)
* :mod:`benchmarks.env` — an env's step rate against its physics (``dextgen bench env``)
* :mod:`benchmarks.update` — one DDPG update against its matmul floor (``dextgen bench update``)
* :mod:`benchmarks.allreduce` — the multi-worker gradient all_reduce (``dextgen bench allreduce``)
* :mod:`benchmarks.train` — a timed real training run (``dextgen bench train``)
* :mod:`benchmarks.retarget` — retargeting IK speed and accuracy (``dextgen-retarget bench``)
"""
