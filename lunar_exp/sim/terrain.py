"""Lunar terrain arena: a tilted plane, sphere-cap protrusions and regolith contact.

Slope and protrusions change per episode by editing model fields (geom pose and size), so the
MJCF is compiled once. The analytic height function (`lunar_exp.sim.surface.terrain_height`) is
the same surface the geoms form; the task uses it for the support direction and clearance.
"""
from __future__ import annotations

from dm_control import composer

from lunar_exp.sim import names as N
from lunar_exp.sim.surface import BURIED_DEPTH

class LunarTerrain(composer.Arena):
    """The arena; solver options and gravity come from conf/env."""

    def _build(self, env_cfg, name="lunar_terrain"):
        super()._build(name=name)
        root = self._mjcf_root
        opt = root.option
        opt.timestep = env_cfg.physics_timestep
        opt.gravity = (0.0, 0.0, -env_cfg.gravity)
        opt.integrator = env_cfg.solver.integrator
        opt.cone = env_cfg.solver.cone
        opt.iterations = env_cfg.solver.iterations
        opt.ls_iterations = env_cfg.solver.ls_iterations
        opt.noslip_iterations = env_cfg.solver.noslip_iterations
        opt.impratio = env_cfg.solver.impratio
        root.visual.headlight.ambient = (0.4, 0.4, 0.4)
        d = env_cfg.soil.impedance
        # Terrain geoms take priority in contact mixing, so their friction/solref/solimp (the
        # regolith, set per episode) define every foot contact. Constant impedance d makes the
        # contact force linear in depth (a spring), see docs/formulation.md.
        terrain = dict(contype=0, conaffinity=1, priority=1, solimp=(d, d, 0.001, 0.5, 2),
                       condim=3, group=2)
        # The terrain lives in a jointless body welded to the world: MuJoCo recomputes its pose
        # from body_quat every step (world-body geoms keep their compile-time pose), so the
        # slope is set per episode by one model field, and rocks sit in the slope frame.
        body = root.worldbody.add("body", name=N.TERRAIN_BODY)
        body.add("geom", name=N.TERRAIN_PLANE, type="plane", size=(20, 20, 0.1),
                 rgba=(0.55, 0.53, 0.5, 1), **terrain)
        for i in range(env_cfg.protrusions.max_count):
            body.add("geom", name=N.protrusion(i), type="sphere", size=(0.1,),
                     pos=(0, 0, -BURIED_DEPTH), rgba=(0.45, 0.42, 0.4, 1), **terrain)
        root.worldbody.add("light", pos=(0, 0, 6), dir=(0, 0, -1), directional=True)
