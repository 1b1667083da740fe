"""The command-line tools, commands of ``mjx-push`` (agents/__main__.py): evaluate, export, video, plot,
benchmark (``benchmark train``), profile_update (``benchmark update``), table2."""
