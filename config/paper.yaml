# The paper's parameters: 5760 x 5760 panorama (Quest 2), its rtrace options.
# Use: snakemake --cores N all --configfile config/paper.yaml   (hours per stage)
device: quest2
output:
  scale: 1                    # the Quest 2 profile: 5760 x 5760
tiles: 64
headset:
  stage: E                    # the paper's study picture: jittered, x3, Gaussian .55
view:
  pole_merge: null            # the paper's method: the full eye separation at the poles
rtrace:
  dt: 0.05
  dj: 0
  ds: 0.15
  dc: 0.75
  dr: 3
  dp: 512
  st: 0.15
  ab: 3
  aa: 0.1
  ar: 512
  ad: 4096
  as: 2048
  lr: 8
  lw: 0.005
validation:
  max_rmse: 15.65
