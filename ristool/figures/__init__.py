"""The paper's figures, drawn from saved tables (matplotlib's object API: no global pyplot state)."""
