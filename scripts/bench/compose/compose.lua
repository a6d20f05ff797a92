-- Composition (see compose.ccl): each worker instance's locals become arrays indexed by k;
-- one outer iteration is one scheduler step: the 16 workers' guards in order, then the monitor's.
local nworkers, limit = 16, 400000
local x, count = {}, {}
for k = 0, nworkers - 1 do x[k] = k; count[k] = 0 end
local total, events, steps = 0, 0, 0
while true do
  for k = 0, nworkers - 1 do
    if true then x[k] = (x[k] * 75 + k + 74) % 65537; count[k] = count[k] + 1 end
    if x[k] % 16 == k then total = total + x[k] % 100; events = events + 1 end
    if x[k] < 1000 then total = total - 1 end
  end
  if true then steps = steps + 1 end
  if steps >= limit then
    io.write(string.format("%d %d\n", total, events))
    os.exit(0)
  end
end
