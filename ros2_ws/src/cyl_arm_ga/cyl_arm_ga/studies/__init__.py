"""The studies on top of the GA: the comparison of the paper's controllers (comparison.py),
its bag and report, the robustness and trade-off studies, deployment.

They use the GA, the twin and the episodes below them; nothing below imports them, and the
`compare` command (cyl_arm_ga.commands.compare) runs them."""
