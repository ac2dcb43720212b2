% Octave side of tools/compare_octave.sh on the files octave_compare_dump wrote:
%   octave-cli -q compare_octave.m OUT_DIR
% 1. n4sid (control package) at order 4 on the replication's estimation data as our
%    identification got it (low-passed only when its settings smooth; off by default),
%    simulated on the raw validation run from the least-squares initial state (as ours),
%    fit = 100 (1 - ||y - yhat|| / ||y - mean(y)||) per output.
% 2. qp (Octave core) on every QP the dump holds: the first move against the controller's, the
%    full dU and the objective against core/mpc's Hildreth, the constraint violation, times.
1;
pkg load control
warning('off', 'all');  % SLICOT's notes on the data: the fits say what matters

function f = fitp(y, yh)
  f = 100 * (1 - norm(y - yh) / norm(y - mean(y)));
end

function yh = simx0(sys, u, y)
  % Simulation from the least-squares initial state, any number of outputs.
  [a, b, c, d] = ssdata(sys);
  n = rows(a); N = rows(u); ny = rows(c);
  y0 = lsim(ss(a, b, c, d, sys.Ts), u, [], zeros(n, 1));
  o = zeros(N * ny, n); p = c;
  for k = 1:N
    o((k - 1) * ny + (1:ny), :) = p; p = p * a;
  end
  r = reshape((y - y0)', [], 1);
  x0 = o \ r;
  yh = y0 + reshape(o * x0, ny, N)';
end

out = argv(){1};
e = dlmread(fullfile(out, 'rep_est.csv'));
v = dlmread(fullfile(out, 'rep_val.csv'));
ts = e(2, 1) - e(1, 1);
tic;
sys = n4sid(iddata(e(:, 3:4), e(:, 2), ts), 4);
t = toc;
sysm = sys(:, 1);  % measured input only (drop the noise channels)
yh = simx0(sysm, v(:, 2), v(:, 3:4));
printf('octave replication order 4 (n4sid, the same data): time %8.1f ms  validation fit position %6.2f %%  speed %6.2f %%  max|z| %.6f\n', ...
       1000 * t, fitp(v(:, 3), yh(:, 1)), fitp(v(:, 4), yh(:, 2)), max(abs(eig(sysm.a))));

for name = {'table1', 'constrained'}
  E = dlmread(fullfile(out, [name{1} '_E.csv']));
  M = dlmread(fullfile(out, [name{1} '_M.csv']));
  Q = dlmread(fullfile(out, [name{1} '_qp.csv']));
  n = rows(E); m = rows(M);
  steps = rows(Q);
  dFirst = 0; dFull = 0; dObj = 0; viol = 0; times = zeros(steps, 1); infos = zeros(steps, 1);
  for k = 1:steps
    f = Q(k, 1:n)'; g = Q(k, n + (1:m))';
    duOurs = Q(k, n + m + 1); xOurs = Q(k, n + m + 4 + (1:n))';
    tic;
    [x, obj, info] = qp(zeros(n, 1), E, f, [], [], [], [], [], M, g);
    times(k) = toc;
    infos(k) = info.info;
    objOurs = 0.5 * xOurs' * E * xOurs + f' * xOurs;
    dFirst = max(dFirst, abs(x(1) - duOurs));
    dFull = max(dFull, max(abs(x - xOurs)));
    dObj = max(dObj, abs(obj - objOurs) / max(1, abs(obj)));
    viol = max(viol, max([M * xOurs - g; 0]));
  end
  oursUs = sort(Q(:, n + m + 3));
  printf('octave qp %-12s %d QPs, %d solved (info 0): qp median %.1f us (max %.1f) against our controller step median %.2f us\n', ...
         name{1}, steps, sum(infos == 0), 1e6 * median(times), 1e6 * max(times), oursUs(ceil(steps / 2)));
  printf('compare qp %-12s first move max |ours - octave| %.2e %%; full dU max %.2e %%; objective max rel. diff %.2e; our max violation %.2e\n', ...
         name{1}, dFirst, dFull, dObj, viol);
end
