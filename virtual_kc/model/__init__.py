"""Config loading and validation into a frozen :class:`SuspensionModel`."""
from .model import SuspensionModel, load_model, model_from_text, model_from_data, DIRECTIONS  # noqa: F401
