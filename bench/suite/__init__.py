"""The scenario suite: one YAML file is a whole virtual test (simulate, identify the baseline,
monitor, check the expectations), a runner with a content-addressed cache and a process pool,
JUnit/JSON outputs and a pytest plugin.  Sits above the simulation (:mod:`bench.cosim`) and the
packages it drives (:mod:`identification`, :mod:`monitoring`); the command line sits above it.
"""
