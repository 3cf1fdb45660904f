"""The built-in guidance policies, by family, registered in ``skillsim.policy.GUIDANCE`` on
import (``import skillsim`` does it):

* :mod:`~skillsim.guidance.skill`: skill execution on the skill transfer, the paper's
  (``paper``, Eq. 6-7 exactly) and the product's (``skill``);
* :mod:`~skillsim.guidance.baselines`: ``damping``, ``canceller``, ``fixture``,
  ``trajectory``, ``channel``, ``field``, ``counter-field``, ``random``;
* :mod:`~skillsim.guidance.training`: ``fading``, ``assist-as-needed`` (wrappers of another
  policy) and ``error-augmentation``;
* :mod:`~skillsim.guidance.inputs`: the files they read and the command line's overrides.
"""

from skillsim.guidance.baselines import (
    CounterField,
    DampingGuidance,
    ErrorClamp,
    ForceField,
    PathTracker,
    RandomGuidance,
    TrajectoryGuidance,
    TremorCanceller,
    VirtualFixture,
    bandpass_coefficients,
    closest_point,
)
from skillsim.guidance.inputs import check_inputs, guidance_overrides, load_skillnet
from skillsim.guidance.skill import (
    PaperGuidance,
    SkillGuidance,
    extrapolate,
    median_of_last,
    predict,
)
from skillsim.guidance.training import (
    AssistAsNeeded,
    ErrorAugmentation,
    FadingGuidance,
    ScaledGuidance,
    scaled,
)
from skillsim.policy import GUIDANCE, WRAPPERS

__all__ = [
    "AssistAsNeeded",
    "CounterField",
    "DampingGuidance",
    "ErrorAugmentation",
    "ErrorClamp",
    "FadingGuidance",
    "ForceField",
    "PaperGuidance",
    "PathTracker",
    "RandomGuidance",
    "ScaledGuidance",
    "SkillGuidance",
    "TrajectoryGuidance",
    "TremorCanceller",
    "VirtualFixture",
    "bandpass_coefficients",
    "check_inputs",
    "closest_point",
    "extrapolate",
    "guidance_overrides",
    "load_skillnet",
    "median_of_last",
    "predict",
    "scaled",
]

GUIDANCE.update(
    {
        "paper": PaperGuidance,
        "skill": SkillGuidance,
        "damping": DampingGuidance,
        "canceller": TremorCanceller,
        "fixture": VirtualFixture,
        "trajectory": TrajectoryGuidance,
        "channel": ErrorClamp,
        "field": ForceField,
        "counter-field": CounterField,
        "random": RandomGuidance,
        "fading": lambda config: FadingGuidance(VirtualFixture(config), config),
        "assist-as-needed": lambda config: AssistAsNeeded(VirtualFixture(config), config),
        "error-augmentation": ErrorAugmentation,
    }
)
WRAPPERS.update({wrapper.prefix: wrapper for wrapper in (FadingGuidance, AssistAsNeeded)})
