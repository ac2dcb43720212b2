% Octave side of the identification suite in tools/compare_octave.sh: n4sid (control package,
% SLICOT) at the true plant's order on every case's estimation run, simulated on its validation
% run from the least-squares initial state (as ours), fit = 100 (1 - ||y - yhat|| / ||y - mean(y)||)
% per output, and n4sid's least wall and CPU time (cputime: every thread of the process, so
% OpenBLAS's too) of five calls. One CSV line per case: name,wall_ms,cpu_ms,max|z|,fit1[,fit2],
% or name,error,MESSAGE when n4sid fails.
%   octave-cli -q compare_octave_suite.m SUITE_DIR
1;
pkg load control
warning('off', 'all');

function f = fitp(y, yh)
  f = 100 * (1 - norm(y - yh) / norm(y - mean(y)));
end

function d = readsuite(path)
  fid = fopen(path, 'r');
  do
    l = fgetl(fid);
  until ~ischar(l) || (numel(l) > 0 && l(1) ~= '#')   % the column-name row
  d = dlmread(fid, ',');
  fclose(fid);
end

function yh = simx0(a, b, c, u, y)
  n = rows(a); N = rows(u); ny = rows(c);
  y0 = lsim(ss(a, b, c, zeros(ny, columns(b)), 1), u, [], zeros(n, 1));
  o = zeros(N * ny, n); p = c;
  for k = 1:N
    o((k - 1) * ny + (1:ny), :) = p; p = p * a;
  end
  x0 = o \ reshape((y - y0)', [], 1);
  yh = y0 + reshape(o * x0, ny, N)';
end

dir = argv(){1};
fid = fopen(fullfile(dir, 'manifest.csv'), 'r');
fgetl(fid);
while true
  l = fgetl(fid);
  if ~ischar(l), break; end
  f = strsplit(l, ',');
  name = f{1}; nx = str2double(f{3}); nu = str2double(f{4}); ny = str2double(f{5});
  ts = str2double(f{6});
  e = readsuite(fullfile(dir, [name '_est.csv']));
  v = readsuite(fullfile(dir, [name '_val.csv']));
  ue = e(:, 1 + (1:nu)); ye = e(:, 1 + nu + (1:ny));
  uv = v(:, 1 + (1:nu)); yv = v(:, 1 + nu + (1:ny));
  % The least time of five calls (the machine is shared; the first call of a session also
  % loads the package's functions, so one warm-up call on the first case comes before).
  if ~exist('warmed', 'var')
    sys = n4sid(iddata(ye, ue, ts), nx);  % with an output: without one it plots
    warmed = true;
  end
  t = inf; tc = inf;
  try
    for rep = 1:5
      tic; c0 = cputime;
      sys = n4sid(iddata(ye, ue, ts), nx);
      tc = min(tc, cputime - c0);
      t = min(t, toc);
    end
  catch err
    % SLICOT can fail outright (IB01CD: "the SVD did not converge" on some random plants):
    % said for this case, and the others still run.
    printf('%s,error,%s\n', name, strrep(strtrim(err.message), ',', ';'));
    continue;
  end
  [a, b, c, d] = ssdata(sys);
  b = b(:, 1:nu);  % measured inputs only (drop the noise channels)
  yh = simx0(a, b, c, uv, yv);
  printf('%s,%.3f,%.3f,%.6f', name, 1000 * t, 1000 * tc, max(abs(eig(a))));
  for o = 1:ny
    printf(',%.4f', fitp(yv(:, o), yh(:, o)));
  end
  printf('\n');
end
fclose(fid);
