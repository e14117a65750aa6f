"""Every status a run can have, in one place.

A method's solve ends with one of the method statuses (its own claim, checked by the judge);
the harness records a run whose method or program broke with one of the run statuses. Both the
methods and the harness import them from here, so a status is spelled once.
"""

#: the method's stop rule held and the judge confirmed the answer
CONVERGED = "converged"
#: the iteration cap was reached first
MAX_ITERATIONS = "max-iterations"
#: the run's time limit was reached first
TIME_LIMIT = "time-limit"
#: the method gave up, or the judge refused its claim of convergence
FAILED = "failed"
#: the method raised, or an external program's answer is not an answer
ERROR = "error"
#: the statuses a method's solve returns
STATUSES = (CONVERGED, MAX_ITERATIONS, TIME_LIMIT, FAILED, ERROR)
#: an isolated worker, or an external program, ran past the run's time limit and was killed
TIMEOUT = "timeout"
#: an isolated worker, or an external program, ended before it answered
CRASHED = "crashed"
#: every status a recorded run has: the methods' own and those the harness records
RUN_STATUSES = (*STATUSES, TIMEOUT, CRASHED)
