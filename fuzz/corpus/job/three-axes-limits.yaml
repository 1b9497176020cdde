samples: 20
sample_time: 0.01
axes:
  - name: joint1
    reference: ref.csv
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {order: 2, cutoff: 0.2}
  - name: joint2
    model: {num: [0.0, 0.05, 0.03], den: [1.0, -1.2, 0.4]}
    algorithm: kalman
    zeta: 100
    p0: 10
  - name: joint3
    algorithm: traditional
    l_filter: {gain: 0.9, shift: 1}
    u_max: 0.05
