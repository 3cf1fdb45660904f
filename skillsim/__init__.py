"""skillsim: a simulated mentor-trainee haptic loop for robotic-surgery training.

Importing the package registers the guidance policies of :mod:`skillsim.guidance` in
``skillsim.session.GUIDANCE``.
"""

from skillsim import guidance as _guidance  # noqa: F401  (registers the policies)
