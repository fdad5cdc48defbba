"""The typer commands. Presentation only: no physics here."""
