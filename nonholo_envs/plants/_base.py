"""What both plants share: their parameters, model name and the compiled kernels' inputs."""

from __future__ import annotations

import numpy as np

from nonholo_envs.plants._kernels import model_code


class CompiledPlant:
    """A plant whose dynamics are compiled kernels of (parameter vector, model code).

    Subclasses set ``params_type`` (a frozen dataclass with ``as_array()``).
    """

    params_type: type

    def __init__(self, params=None, model: str = "exact") -> None:
        if params is None:
            params = self.params_type()
        if not isinstance(params, self.params_type):
            raise TypeError(f"params must be a {self.params_type.__name__}, got "
                            f"{type(params).__name__}")
        self.params = params
        self.model = model
        self._model = model_code(model)
        self._p = params.as_array()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(params={self.params!r}, model={self.model!r})"

    @property
    def kernel_params(self) -> np.ndarray:
        """The parameter vector the compiled kernels take (the derivation's ``PARAM_NAMES``
        order; read-only by convention: the plant is immutable)."""
        return self._p

    @property
    def kernel_model(self) -> int:
        """The compiled kernels' code of :attr:`model`."""
        return self._model
