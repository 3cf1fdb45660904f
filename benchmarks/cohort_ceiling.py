"""How separable the default synthetic cohort is, from the subjects' *true* hand parameters.

A logistic regression on the parameters themselves (no simulation, no windows) bounds what
any classifier of the simulated trajectories can reach at subject level.

    python benchmarks/cohort_ceiling.py
"""

from __future__ import annotations

import numpy as np

from skillsim import cohort
from skillsim.skillnet.reference import LogisticRegression

PARAMETERS = {
    "tremor amplitude": lambda p: np.log(p.tremor_amp_m),
    "submovements": lambda p: np.log(p.jerk_amp_m),
    "jitter": lambda p: np.log(p.noise_amp_m),
    "wander": lambda p: np.log(p.wander_amp_m),
    "delay": lambda p: p.delay_s,
    "internal-model gain": lambda p: p.feedforward_gain,
}
SETS = {
    "tremor amplitude only": ["tremor amplitude"],
    "tremor, submovements, jitter": ["tremor amplitude", "submovements", "jitter"],
    "... and wander": ["tremor amplitude", "submovements", "jitter", "wander"],
    "all six class parameters": list(PARAMETERS),
}


def table(config: cohort.CohortConfig) -> tuple[np.ndarray, np.ndarray]:
    people = cohort.subjects(config)
    x = np.array([[f(s.profile) for f in PARAMETERS.values()] for s in people])
    return x, np.array([s.label for s in people], dtype=float)


def main() -> None:
    fit_x, fit_y = table(cohort.CohortConfig(subjects_per_class=2000, split="ceiling-fit"))
    test_x, test_y = table(cohort.CohortConfig(subjects_per_class=100, split="test"))
    names = list(PARAMETERS)
    print("# subject-level accuracy from the true parameters, held-out test subjects (100 + 100)")
    for label, chosen in SETS.items():
        cols = [names.index(c) for c in chosen]
        model = LogisticRegression().fit(fit_x[:, cols], fit_y)
        accuracy = np.mean((model.predict(test_x[:, cols]) > 0.5) == test_y)
        print(f"{label:34s} {accuracy:6.3f}")


if __name__ == "__main__":
    main()
