"""The five multi-objective genetic algorithms of the source study (sec. 4.8).

VEGA (Schaffer 1985), WBGA (Hajela & Lin 1992), MOGA (Fonseca & Fleming 1993),
NSGA-II (Deb et al. 2002) and SPEA (Zitzler & Thiele 1999), sharing the binary
coding and operators of :mod:`.operators`, the dominance tools of :mod:`.pareto`,
the options of :mod:`.options` and the run / result machinery of :mod:`.common`.
Each evaluates a whole generation with one ``problem.objectives_batch`` call.
See docs/genetic.md.
"""

from fprlog.optimizers.genetic.moga import MOGA
from fprlog.optimizers.genetic.nsga2 import NSGA2
from fprlog.optimizers.genetic.spea import SPEA
from fprlog.optimizers.genetic.vega import VEGA
from fprlog.optimizers.genetic.wbga import WBGA

__all__ = ["VEGA", "WBGA", "MOGA", "NSGA2", "SPEA"]
