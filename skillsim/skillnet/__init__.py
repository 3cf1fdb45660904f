"""SkillNet: the paper's skill classifier, its data pipeline and training (torch/numpy only;
this package never imports the simulator)."""
