"""parkplan: model-based parking planning with imagination."""
