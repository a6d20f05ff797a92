-- Record updates (see records.ccl). Records are tables; `r << s` is `merge`, which builds a
-- new table as CCL builds a new record. Lua tables are unordered, so `show` is given the
-- field order of each record (merges here only overwrite existing fields).
local function merge(r, s)
  local out = {}
  for k, v in pairs(r) do out[k] = v end
  for k, v in pairs(s) do out[k] = v end
  return out
end

local function show(r, order)
  local parts = {}
  for j, f in ipairs(order) do
    local v, o = r[f[1]], f[2]
    if o then v = show(v, o) elseif type(v) == "string" then v = '"' .. v .. '"' end
    parts[j] = f[1] .. " := " .. v
  end
  return "[ " .. table.concat(parts, ", ") .. " ]"
end

local n, t = 2000000, 0
local ball = { x = 500, v = 3, bounces = 0, name = "ball" }
local walls = { lo = { at = 0, hits = 0 }, hi = { at = 1000, hits = 0 } }
local stats = { steps = 0, far = 0 }
local sample = { x = 0, at = 0, tag = "s" }
while true do
  if true then ball.x = ball.x + ball.v; stats.steps = stats.steps + 1; t = t + 1 end
  if ball.x >= walls.hi.at and ball.v > 0 then
    ball = merge(ball, { v = 0 - ball.v, bounces = ball.bounces + 1 })
    walls.hi.hits = walls.hi.hits + 1
  end
  if ball.x <= walls.lo.at and ball.v < 0 then
    ball = merge(ball, { v = 1 + t % 5, bounces = ball.bounces + 1 })
    walls.lo.hits = walls.lo.hits + 1
  end
  if ball.x > 900 or ball.x < 100 then stats.far = stats.far + 1 end
  if t % 2 == 0 then sample = merge(sample, { x = ball.x, at = t }) end
  if t % 1000 == 0 then walls = merge(walls, { hi = merge(walls.hi, { at = 900 + t % 200 }) }) end
  if t >= n then
    local wall = { { "at" }, { "hits" } }
    io.write(show(ball, { { "x" }, { "v" }, { "bounces" }, { "name" } }), "\n",
      show(walls, { { "lo", wall }, { "hi", wall } }), "\n",
      show(stats, { { "steps" }, { "far" } }), "\n",
      show(sample, { { "x" }, { "at" }, { "tag" } }), "\n")
    os.exit(0)
  end
end
