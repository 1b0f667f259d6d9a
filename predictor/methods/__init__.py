"""The predictor methods, one module each, every one a :class:`predictor.interface.TrajectoryPredictor`:
:mod:`.paper` (the paper's method, ``paper`` and ``fixed``), :mod:`.adaptive` (the spin-aware extension,
``adaptive``), :mod:`.poly` (the baseline [14], ``poly``), :mod:`.physics` (the drag + Magnus EKF, ``physics``),
:mod:`.learned` (the neural network, ``learned``); :mod:`.base` holds what the model-based methods share.
:func:`predictor.make_predictor` builds them by name (:mod:`predictor.registry`)."""
