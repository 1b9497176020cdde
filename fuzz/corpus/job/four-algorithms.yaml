# four axes, one per algorithm
samples: 60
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
    backend: dense
  - name: joint2
    model: {num: [0.0, 0.05, 0.03], den: [1.0, -1.2, 0.4]}
    algorithm: kalman
    zeta: 100
    p0: 10
    r_n: 1.0e-4
    r_delta_d: 1.0e-5
  - name: joint3
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: fixed_gain
    zeta: 1000
    weight_filter: {order: 1, cutoff: 0.3}
    kappa: 0.5
  - name: joint4
    algorithm: traditional
    q_filter: {order: 2, cutoff: 0.3}
    l_filter: {gain: 0.9, shift: 1}
