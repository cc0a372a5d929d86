# The paper's QC: moving average of the previous 5 good slices, 25 % tolerance.
enabled: true
reference: causal
