"""Studies over the suite: kb_sweep, kb_sweep_summary, kb_ablation, kb_bench, kb_demo."""
