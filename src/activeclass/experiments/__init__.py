"""The paper's experiments and the real-data benchmark: clients of the core library.

Each experiment implements :class:`activeclass.experiments.protocol.Experiment`; the runner
behind ``activeclass reproduce`` lists them through
:func:`activeclass.experiments.protocol.registry`. The core (``activeclass.*``) never imports
this package.
"""
