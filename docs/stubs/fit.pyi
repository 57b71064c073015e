# fit helper: no new Python-visible names. Edmd.add_trajectory / Edmd.fit keep their
# signatures (see the control stub); only the accumulation behind them changed.
