"""Bisimulation algorithms on generic LTSs, one module per algorithm (mCRL2's ``detail/``).

The public entry points are in :mod:`dcaverify.minimise`.
"""
