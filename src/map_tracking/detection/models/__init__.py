"""CenterNet architectures with the official layer names; see ``registry`` for the configurations."""
from .registry import ARCHS, TASKS, arch_spec, build_model, official_weights, task_heads  # noqa: F401
