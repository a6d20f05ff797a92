# Composition (see compose.ccl): each worker instance's locals become lists indexed by k;
# one outer iteration is one scheduler step: the 16 workers' guards in order, then the monitor's.
import sys


def main():
    nworkers, limit = 16, 400000
    x = list(range(nworkers))
    count = [0] * nworkers
    total, events, steps = 0, 0, 0
    while True:
        for k in range(nworkers):
            if True:
                x[k] = (x[k] * 75 + k + 74) % 65537
                count[k] += 1
            if x[k] % 16 == k:
                total += x[k] % 100
                events += 1
            if x[k] < 1000:
                total -= 1
        if True:
            steps += 1
        if steps >= limit:
            print(total, events)
            sys.exit(0)


main()
