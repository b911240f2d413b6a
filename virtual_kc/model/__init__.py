"""Config loading and validation into a frozen :class:`SuspensionModel`."""
from .model import SuspensionModel
from .loading import load_model, model_from_text, model_from_data
from .elements import DIRECTIONS
