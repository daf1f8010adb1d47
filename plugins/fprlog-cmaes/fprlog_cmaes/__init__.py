"""fprlog-cmaes: CMA-ES (Hansen & Ostermeier 2001) as an fprlog optimizer plugin."""

from fprlog_cmaes.cmaes import CMAES

__version__ = "0.1.0"
__all__ = ["CMAES", "__version__"]
