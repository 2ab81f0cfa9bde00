"""The ``farmcover`` command line (typer). Commands parse and delegate; they hold no logic of their own."""
