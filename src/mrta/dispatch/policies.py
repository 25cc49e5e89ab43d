"""Names of the dispatch policies (a light module: the CLI parser reads it at start-up).

See :mod:`mrta.dispatch.dispatcher` for what each policy does.
"""

#: Dispatch policies, in the order shown to users.
POLICIES = ("replan", "insertion", "nearest-idle", "batch")
