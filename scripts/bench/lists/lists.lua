-- List-heavy code (see lists.ccl). Lua has no list library, so map/filter/foldl/rev/concat
-- are the plain loops a Lua programmer writes; the lambdas are still called per element.
-- Lists are 1-based tables here; CCL index j is Lua index j + 1.
local function map(f, l) local r = {} for j = 1, #l do r[j] = f(l[j]) end return r end
local function filter(p, l)
  local r = {} for j = 1, #l do if p(l[j]) then r[#r + 1] = l[j] end end return r
end
local function foldl(f, z, l) for j = 1, #l do z = f(z, l[j]) end return z end
local function rev(l) local r, n = {}, #l for j = 1, n do r[j] = l[n - j + 1] end return r end
local function concat(a, b)
  local r = table.move(a, 1, #a, 1, {}) return table.move(b, 1, #b, #a + 1, r)
end
local function squares(n, m) local r = {} for j = 1, n do r[j] = (j * j) % m end return r end

local size, rounds = 500, 1000
local L = {}
for j = 1, size do L[j] = j - 1 end
local i, round, total, check = 0, 0, 0, 0
local M, E, C
while true do
  if i < size then L[i + 1] = (L[i + 1] * 7 + round + i) % 1000; i = i + 1 end
  if i == size then
    M = map(function(x) return x * x % 1009 end, L)
    E = filter(function(x) return x % 2 == 0 end, M)
    C = concat(concat(E, rev(E)), squares(50, round + 7))
    total = total + foldl(function(a, b) return a + b end, 0, C) + #C
    check = (check * 31 + C[#C // 2 + 1] + M[round % size + 1]) % 1000003
    local head = L[1]
    L = table.move(L, 2, #L, 1, {}); L[#L + 1] = head
    i = 0
    round = round + 1
  end
  if round == rounds then
    io.write(string.format("%d %d %d %d\n", total, check, L[1], L[size]))
    os.exit(0)
  end
end
