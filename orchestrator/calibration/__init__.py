"""Closing the loop with measured data: residual, candidate effects, model selection, augmented model.

Modules: :mod:`.loop_model` (the linear loop a candidate edits), :mod:`.residual` (model vs data),
:mod:`.characterize` (what the residual looks like), :mod:`.candidates` (the effect library, one plug-in
module per effect), :mod:`.fit` (bounded regularized least squares + information criterion),
:mod:`.calibrate` (the select-add-repeat loop), :mod:`.report` (report.md and plots).
"""
