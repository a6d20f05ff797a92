-- Real arithmetic (see pid.ccl). `ep` plays the part of CCL's 'e: the error before the last
-- assignment of e. Operator order matches the CCL source, so results agree to the last bit.
local n, dt, mass, spring, damping = 2000000, 0.001, 2.0, 3.0, 0.5
local kp, ki, kd, umax, target = 40.0, 10.0, 5.0, 25.0, 1.0
local x, v, e, ep, integ, u, cost, t = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0
while true do
  if true then
    ep = e; e = target - x; integ = integ + e * dt; u = kp * e + ki * integ + kd * (e - ep) / dt
  end
  if u > umax then u = umax end
  if u < 0.0 - umax then u = 0.0 - umax end
  if true then
    v = v + (u - spring * x - damping * v) / mass * dt
    x = x + v * dt
    cost = cost + e * e * dt
    t = t + 1
  end
  if t % 2000 == 0 then target = 0.0 - target end
  if t >= n then
    io.write(string.format("%f %f %f %f\n", x, v, integ, cost))
    os.exit(0)
  end
end
