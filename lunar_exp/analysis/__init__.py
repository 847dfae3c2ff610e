"""Post-hoc analysis of recorded episodes (touchdowns, tables)."""
