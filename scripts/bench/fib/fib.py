# Recursive fun (see fib.ccl). fib is a module global, as in CCL, where a top-level fun is a
# global.


def fib(n):
    if n < 2:
        return n
    return fib(n - 1) + fib(n - 2)


print(fib(32))
