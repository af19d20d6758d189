# Small budgets for a first look and for CI: the schema's defaults (ProfileConfig in ristool/config/schema.py).
# The paper's budgets are profile=paper.

name: quick
