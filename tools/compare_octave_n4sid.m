% Octave side of tools/compare_octave_n4sid.sh: n4sid (control package, SLICOT) on the EMPS
% data, validation fit 100 (1 - ||y - yhat|| / ||y - mean(y)||) for orders 2..4.
% Usage: octave-cli -q compare_octave_n4sid.m DATA_DIR PREPARED_DIR
% DATA_DIR holds the raw EMPS CSVs; PREPARED_DIR the exact data our side used (written by
% ident_compare: offset-free force, 50 Hz by anti-alias decimation).
1;
pkg load control
warning('off', 'all');  % SLICOT's unstable-A notes: reported in the table instead

function f = fitp(y, yh)
  f = 100 * (1 - norm(y - yh) / norm(y - mean(y)));
end

function d = readcsv(path)
  % Skips '#' header lines and the column-name row; time, input, output columns.
  fid = fopen(path, 'r');
  rows = {};
  while true
    l = fgetl(fid);
    if ~ischar(l), break; end
    if isempty(l) || l(1) == '#' || any(isletter(l(1))), continue; end
    rows{end + 1} = sscanf(l, '%f,')'; %#ok<AGROW>
  end
  fclose(fid);
  d = cell2mat(rows');
end

function [yh, x0] = simx0(sys, u, y)
  % Simulation from the least-squares initial state (as our side does).
  [a, b, c, d] = ssdata(sys);
  n = rows(a); N = rows(u);
  y0 = lsim(ss(a, b, c, d, sys.Ts), u, [], zeros(n, 1));
  o = zeros(N, n); p = c;
  for k = 1:N
    o(k, :) = p; p = p * a;
  end
  x0 = o \ (y - y0);
  yh = y0 + o * x0;
end

function s = pct(f)
  % A fit as text; diverged simulations give huge negative numbers.
  if abs(f) < 1e4, s = sprintf('%7.2f %%', f); else, s = sprintf('%9.2e %%', f); end
end

function s = ifelse_str(c, a, b)
  if c, s = a; else, s = b; end
end

args = argv();
raw = args{1};
prep = args{2};
cases = {'1kHz', 'est_1khz.csv', 'val_1khz.csv'; '50Hz', 'est_50hz.csv', 'val_50hz.csv'};
for c = 1:rows(cases)
  e = readcsv(fullfile(prep, cases{c, 2}));
  v = readcsv(fullfile(prep, cases{c, 3}));
  ts = e(2, 1) - e(1, 1);
  for n = 2:4
    tic;
    sys = n4sid(iddata(e(:, 3), e(:, 2), ts), n);
    t = toc;
    sysm = sys(:, 1);  % measured input only (drop the noise channel)
    yz = lsim(sysm, v(:, 2), [], zeros(n, 1));
    yx = simx0(sysm, v(:, 2), v(:, 3));
    printf('octave n4sid          %s order %d: time %8.1f ms  validation fit %s (x0 = 0: %s)%s\n', ...
           cases{c, 1}, n, 1000 * t, pct(fitp(v(:, 3), yx)), pct(fitp(v(:, 3), yz)), ...
           sprintf('  max|z| %.6f', max(abs(eig(sysm.a)))));
  end
end

% The README's reference setting: raw data (force offset kept), x0 = 0; 50 Hz by taking every
% 20th sample (no anti-alias filter).
E0 = dlmread(fullfile(raw, 'emps_estimation.csv'), ',', 1, 0);
V0 = dlmread(fullfile(raw, 'emps_validation.csv'), ',', 1, 0);
for q = [1, 20]
  E = E0(1:q:end, :); V = V0(1:q:end, :);
  for n = 2:4
    tic;
    sys = n4sid(iddata(E(:, 3), E(:, 2), 0.001 * q), n);
    t = toc;
    sysm = sys(:, 1);
    yz = lsim(sysm, V(:, 2), [], zeros(n, 1));
    printf('octave n4sid, README setting (raw%s) %s order %d: time %8.1f ms  fit (x0 = 0) %s%s\n', ...
           ifelse_str(q == 1, '', ', every 20th sample'), ifelse_str(q == 1, '1kHz', '50Hz'), n, 1000 * t, pct(fitp(V(:, 3), yz)), ...
           sprintf('  max|z| %.6f', max(abs(eig(sysm.a)))));
  end
end
