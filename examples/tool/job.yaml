# The worked example of the README: two axes of a simulated machine (example 2) learn the
# same repeated move, one with the paper's adaptive ILC, one with the traditional Q/L ILC.
samples: 500
sample_time: 0.004
axes:
  - name: joint1
    reference: ref.csv
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    p0: 1.0e4
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
    delta_g: 0.5
    u_max: 0.5
  - name: joint2
    reference: ref.csv
    algorithm: traditional
    q_filter: {order: 2, cutoff: 0.2}
    l_filter: {gain: 0.9, shift: 4}
