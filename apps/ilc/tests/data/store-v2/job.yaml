samples: 20
sample_time: 0.01
axes:
  - name: joint1
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
    p0: 1.0e4
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
    delta_g: 0.5
  - name: joint2
    algorithm: traditional
    l_filter: {gain: 0.5, shift: 1}
    q_filter: {order: 2, cutoff: 0.3}
    u_max: 0.4
