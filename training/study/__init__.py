"""The paper's study: ``swimenv sweep`` (the BEM/surrogate grid), ``fit`` (scaling-law
coefficients), ``fit-wake`` (the wake memory) and ``compare`` (surrogate against BEM)."""
