"""The paper's experiments (§III): Table I models with several seeds, Fig. 5 curves, Fig. 4 pictures."""
