-- Guard loop (see guard_loop.ccl): one while iteration per scheduler step, every guard
-- evaluated in order against the current state, exactly as the ordered scheduler does.
local n, i, acc, evens, odds, sevens = 5000000, 0, 0, 0, 0, 0
while true do
  if i % 2 == 0 then evens = evens + 1; acc = acc + i * 3 % 1000 end
  if i % 2 == 1 then odds = odds + 1; acc = acc - i % 1000 end
  if i % 7 == 3 and acc > 0 then sevens = sevens + 1; acc = acc + 7 end
  if true then i = i + 1 end
  if i >= n then
    io.write(string.format("%d %d %d %d\n", acc, evens, odds, sevens))
    os.exit(0)
  end
end
