"""Twin campaigns: the user's :class:`~transgrasp.pipeline.Pipeline` on generated scenes, executed in the twin.

This room sits above :mod:`transgrasp.pipeline`: it draws scenes with :mod:`transgrasp.synth`, computes grasps
with the pipeline and carries them out and judges them with :mod:`transgrasp.sim` (which imports neither).
"""
