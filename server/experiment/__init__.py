"""The paper's experiment as one command or job: train rule sets, evaluate every planner, report.

``plan`` reads an ``auv-experiment/1`` plan; ``work`` turns it into optimisations and evaluation
batches; ``driver`` flies them on an executor with checkpoints; ``results`` and ``statistics`` make
``results.json``; ``report`` writes ``report.md`` and the figures.
"""
