"""The NavGA3C network (paper Fig. 1), its losses and the Table I presets.

The LSTM sizes live here, free of PyTorch, so that agent processes can build states without importing it.
"""

LSTM1_SIZE, LSTM2_SIZE = 64, 256
