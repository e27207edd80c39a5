"""The learned policy: the only place torch is imported (plus :mod:`.policy`'s class).

Modules (import them directly; this package imports nothing, so data collection never pays for torch):

* torch-free: :mod:`.dataset` (EpisodeWriter, load_dataset), :mod:`.targets` (Stage I targets),
  :mod:`.reward` (RewardInfo, RewardWeights, step_reward), :mod:`.synthetic`, :mod:`.ablations`;
* models: :mod:`.encoder` + :mod:`.heads` (Stage I), :mod:`.unet` + :mod:`.diffusion` (Stage II),
  :mod:`.actor` (Stage III), :mod:`.normalize`, :mod:`.checkpoint`;
* training: :mod:`.train` (``train_stage``), :mod:`.ppo` (``PPOTrainer``), :mod:`.trainutil`;
* deployment: :mod:`.policy` (``GraspTunePolicy``), :mod:`.latency`, :mod:`.benchmark`.
"""
