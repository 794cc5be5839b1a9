"""Shared pieces of the ``training`` subcommands, each written once.

``episode``: the one episode runner; ``io``: atomic writes and JSON conversion;
``metrics``: speed errors, power gaps and the scaling-law error (one sign convention:
simulated over predicted, minus one); ``tables``: rich tables whose text (units in
brackets included) is printed literally; ``cli``: the help formatter of every subcommand.
"""
