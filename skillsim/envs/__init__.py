"""Gymnasium adapters over :mod:`skillsim.session`; ``import skillsim`` registers them.

``skillsim/Guidance-v0``: :class:`skillsim.envs.guidance_env.GuidanceEnv`.
:class:`skillsim.envs.recording.RecordEpisode` writes any episode to a Rerun ``.rrd``.
"""

import gymnasium

ENV_IDS = ("skillsim/Guidance-v0",)

gymnasium.register(id=ENV_IDS[0], entry_point="skillsim.envs.guidance_env:GuidanceEnv")
