"""The gymnasium environments: one vehicle, the batched vector env, controllers as policies."""
