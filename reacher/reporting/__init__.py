"""What the notebooks show: tables and statistics, figures, the appendix, the thesis' own numbers,
the benchmark helpers behind bench/ and notebook 03, and the notebook runner."""
