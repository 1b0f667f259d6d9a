"""The packaged default predictor model (default.npz; see predictor.model.DEFAULT_MODEL_PATH)."""
