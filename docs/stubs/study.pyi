# The study helper adds no classes or functions to sasc._sasc: sasc.study and
# sasc.analysis are pure Python (numpy, scipy.stats, matplotlib, tqdm).
