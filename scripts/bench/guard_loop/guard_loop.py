# Guard loop (see guard_loop.ccl): one while iteration per scheduler step, every guard
# evaluated in order against the current state, exactly as the ordered scheduler does.
import sys


def main():
    n, i, acc, evens, odds, sevens = 5000000, 0, 0, 0, 0, 0
    while True:
        if i % 2 == 0:
            evens += 1
            acc += i * 3 % 1000
        if i % 2 == 1:
            odds += 1
            acc -= i % 1000
        if i % 7 == 3 and acc > 0:
            sevens += 1
            acc += 7
        if True:
            i += 1
        if i >= n:
            print(acc, evens, odds, sevens)
            sys.exit(0)


main()
