# Real arithmetic (see pid.ccl). `ep` plays the part of CCL's 'e: the error before the last
# assignment of e. Operator order matches the CCL source, so results agree to the last bit.
import sys


def main():
    n, dt, mass, spring, damping = 2000000, 0.001, 2.0, 3.0, 0.5
    kp, ki, kd, umax, target = 40.0, 10.0, 5.0, 25.0, 1.0
    x, v, e, ep, integ, u, cost, t = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0
    while True:
        if True:
            ep = e
            e = target - x
            integ = integ + e * dt
            u = kp * e + ki * integ + kd * (e - ep) / dt
        if u > umax:
            u = umax
        if u < 0.0 - umax:
            u = 0.0 - umax
        if True:
            v = v + (u - spring * x - damping * v) / mass * dt
            x = x + v * dt
            cost = cost + e * e * dt
            t = t + 1
        if t % 2000 == 0:
            target = 0.0 - target
        if t >= n:
            print("%f %f %f %f" % (x, v, integ, cost))
            sys.exit(0)


main()
