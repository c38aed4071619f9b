"""The studies on top of the GA: the comparison of the paper's controllers (compare.py, the
`compare` command), its bag and report, the robustness and trade-off studies, deployment.

They use the GA, the twin and the episodes below them; nothing below imports them."""
