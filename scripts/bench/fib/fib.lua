-- Recursive fun (see fib.ccl). fib is global, as in CCL, where a top-level fun is a global.
function fib(n)
  if n < 2 then return n else return fib(n - 1) + fib(n - 2) end
end

io.write(string.format("%d\n", fib(32)))
