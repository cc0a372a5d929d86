# The paper's QC: moving average of the previous 5 good slices, 25 % tolerance.
enabled: true
max_rel_change: 0.25
window: 5
reference: causal
