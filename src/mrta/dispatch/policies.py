"""Names of the dispatch policies (a light module: the CLI parser reads it at start-up).

See :mod:`mrta.dispatch.dispatcher` for what each policy does.
"""

#: Dispatch policies, in the order shown to users.
POLICIES = ("replan", "insertion", "nearest-idle", "batch", "cbba", "auction", "cbba-aco")
#: The policies planned by the robots' own agents (:mod:`mrta.dispatch.decentral`).
DECENTRAL_POLICIES = ("cbba", "auction", "cbba-aco")
