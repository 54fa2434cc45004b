"""The methods a control engineer would compare against, built with CasADi (an optional dependency).

:mod:`.casadi_model` states the robots and their zero-order-hold RK4 map symbolically. CasADi is
imported only when one of these is used; without it they raise an error that says how to install it.
"""

from __future__ import annotations

from types import ModuleType

from ..core.errors import UnderactError

#: How to install what the peers need.
INSTALL_HINT = "pip install 'underact[casadi]'"


def require_casadi() -> ModuleType:
    """The ``casadi`` module.

    Returns
    -------
    module

    Raises
    ------
    UnderactError
        When CasADi is not installed, saying how to install it.
    """
    try:
        import casadi
    except ImportError:
        raise UnderactError(f"this needs CasADi, which is not installed: {INSTALL_HINT}") from None
    return casadi
