"""The command-line tools (``python -m agents.<tool>``): evaluate, export, video, plot, benchmark,
profile_update, table2."""
