"""The paper's 1-D toy examples: two-mode demos, k=0 ablation, intersecting S-shaped demos."""
