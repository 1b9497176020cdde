import sys, math
# y = G0 u + d, G0 = 0.1 q^-1 / (1 - 0.9 q^-1) slightly off (0.11), d a sine, plus a seeded ripple
u_file, y_file, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
lines = open(u_file).read().split()
head = lines[0].split(',')
rows = [list(map(float, l.split(','))) for l in lines[1:]]
cols = {h: [r[i] for r in rows] for i, h in enumerate(head)}
out = []
for a in ('joint1', 'joint2'):
    u = cols[a]; y = [0.0]*len(u); prev_y = 0.0; prev_u = 0.0
    for t in range(len(u)):
        y[t] = 0.9*prev_y + 0.11*prev_u
        prev_y, prev_u = y[t], u[t]
    out.append([y[t] + math.sin(0.3*t) + 0.001*math.cos(7.0*t + k) for t in range(len(u))])
with open(y_file, 'w') as f:
    f.write('joint1,joint2\n')
    for t in range(len(out[0])):
        f.write('%.17g,%.17g\n' % (out[0][t], out[1][t]))
