"""bimanual-policies: VoxAct-B's acting/stabilizing behaviour-cloning policy for the bimanual
benchmark (``bimanual``): keyframe datasets rebuilt with the env's observation code, the
networks (``cpu``: a 3-D U-Net; ``paper``: PerAct's PerceiverIO), training, and the policy interface.

    from bimanual_policies import TrainConfig, get_config, train, BimanualPolicy
"""

from bimanual_policies.config import CONFIGS, ModelConfig, TrainConfig, get_config

__version__ = "0.1.0"

__all__ = ["CONFIGS", "ModelConfig", "TrainConfig", "get_config", "train", "BimanualPolicy", "__version__"]


def __getattr__(name: str):
    # torch-heavy parts load on first use.
    if name == "train":
        from bimanual_policies.train import train

        return train
    if name == "BimanualPolicy":
        from bimanual_policies.policy import BimanualPolicy

        return BimanualPolicy
    raise AttributeError(name)
