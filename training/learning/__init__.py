"""Learning a policy: ``swimenv train`` / ``swimenv-train`` (``train``, its arguments,
vector envs, callbacks, hyperparameters, run folders) and ``swimenv learn``
(``learn``, ``learn_bem`` and its report)."""
