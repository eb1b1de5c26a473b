# Ablation "S1+S2 only" (the paper: S3 improves on S1+S2): the control for S3. It continues
# the S2 checkpoint (resume=<s2 run>) for the same budget S3 gets, with the S2 rewards kept
# (no term removed, torque-limit cost unchanged) and the swing sigmas fixed at the tight values
# the S2 curriculum ended on; randomisation and noise stay off as in S1+S2 training. To isolate
# the reward change of S3 alone, add stage.domain_rand=true stage.obs_noise=true.
defaults:
  - s2
  - _self_

name: s12_only
previous: s2
curriculum: null
# the same sigmas as S3 (conf/stage/s3.yaml): where the S2 curriculum left them
inherit_sigmas: true

rewards:
  swing: {params: {sigma_p: 0.1, sigma_r: 1.0}}
