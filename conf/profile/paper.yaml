# The budgets of a full reproduction.
name: paper
realizations: 500
