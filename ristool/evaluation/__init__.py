"""Evaluating a method, below the jobs that write its files: solving a config's method on channels (`solving`),
scoring a solution on the true channels (`scoring`), timing one decision as a user meets it (`timer`), and the
moving evaluation's decisions in time (`timeline`: when each lands; `moving`: each decision scored on the moving
channel). `jobs/`, `api` and `bench/` compose these; none of them writes a file."""
