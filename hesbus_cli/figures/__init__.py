"""Figures of simulation results as PNG files (matplotlib, imported only here):
the paper's Figs. 12-15 and the plots of ``hesbus simulate --plot``."""
