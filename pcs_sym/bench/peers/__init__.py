"""The optional peers of the benchmarks: PyElastica and the paper's DCM code.

Neither is needed by pcs-sym: a missing peer gives a "skipped" case. PyElastica is the
``bench`` extra (and is installed with the ``test`` extra, so the side-by-side case runs
in CI at a small size); DCM is a checkout kept outside this repository, run through
``_dcm_driver.py`` by its own interpreter (it imports nothing from pcs_sym).
"""
