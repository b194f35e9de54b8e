"""What a user reads: figures, interactive and HTML pages, the run, comparison, errata and
Monte Carlo reports, and the animation. Reads results and studies; nothing below imports
it."""
