"""skillsim: a simulated mentor-trainee haptic loop for robotic-surgery training.

Importing the package registers the guidance policies of :mod:`skillsim.guidance` in
``skillsim.policy.GUIDANCE`` and the Gymnasium env ``skillsim/Guidance-v0``.
"""

from skillsim import envs as _envs  # noqa: F401  (registers skillsim/Guidance-v0)
from skillsim import guidance as _guidance  # noqa: F401  (registers the policies)
