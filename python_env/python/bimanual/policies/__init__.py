"""Learning code: the acting / stabilizing behaviour-cloning policy, training and evaluation.

It lives here, inside the ``bimanual`` package, because maturin ships only what lies under
``python-source`` (``python_env/python``); import it as ``bimanual.policies``. Empty until the
policy issue lands: the demonstrations it trains on come from ``bimanual.demos``.
"""
