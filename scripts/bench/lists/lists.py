# List-heavy code (see lists.ccl), written as a Python programmer would: map/filter/reduce
# builtins that call the lambdas per element, slicing for rev/tail, + for concatenation.
import sys
from functools import reduce


def squares(n, m):
    return [(j * j) % m for j in range(1, n + 1)]


def main():
    size, rounds = 500, 1000
    L = list(range(size))
    i, rnd, total, check = 0, 0, 0, 0
    while True:
        if i < size:
            L[i] = (L[i] * 7 + rnd + i) % 1000
            i += 1
        if i == size:
            M = list(map(lambda x: x * x % 1009, L))
            E = list(filter(lambda x: x % 2 == 0, M))
            C = E + E[::-1] + squares(50, rnd + 7)
            total = total + reduce(lambda a, b: a + b, C, 0) + len(C)
            check = (check * 31 + C[len(C) // 2] + M[rnd % size]) % 1000003
            L = L[1:] + [L[0]]
            i = 0
            rnd += 1
        if rnd == rounds:
            print(total, check, L[0], L[size - 1])
            sys.exit(0)


main()
