"""The paper's studies on the kite's physics: the dive's reference generator, tracking
controller and σ monitor, the reference optimiser, the robustness index μ† and Table 1.
Imports :mod:`orchestrator.cosim` and :mod:`orchestrator.kite`; nothing of
:mod:`orchestrator.cli`.
"""
