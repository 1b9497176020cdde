samples: 5
axes:
  - name: x
    algorithm: traditional
    l_filter: {gain: 0.9, shift: 1}
