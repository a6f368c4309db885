function ok = ppmc_check_cert(matfile, verbose)
% PPMC_CHECK_CERT  Re-check the LMIs (29) of a ppmc-verify certificate in MATLAB or GNU Octave.
%
%   ok = ppmc_check_cert('paper-pmsm.mat') loads the file written by
%   `ppmc-verify certify --mat` and tests every LMI in the solver's scaled
%   coordinates (struct `scaled` of the file) with chol:
%
%     positivity[mode j]:  S' (P - E' W E) S                  > 0
%     decrease[mode j]:   -S' (A' P + P A + E' U E) S         > 0
%
%   plus the multipliers: every entry >= 0 ('nonneg') or U, W > 0 ('pd').
%   A matrix M counts as positive definite when chol succeeds on M - d I,
%   where d bounds the round-off of forming M from its factors and of the
%   factorisation (d = 8 (n+3) eps ||M_abs||_1, M_abs the same product with
%   absolute values).  One line per check; ok is true when all pass.
%
%   The same LMIs in the original coordinates (top-level variables) are
%   reported for information: there the paper's gains make the margins
%   (~1e-12) smaller than d, so double precision cannot decide them; the
%   scaling is an exact power-of-two congruence (times a positive time
%   factor), so the scaled LMIs decide the same question.
%
%   This is a floating-point cross-check.  The exact check is
%   `ppmc-verify check-cert FILE.json` (rational arithmetic, no solver).

  if nargin < 2
    verbose = true;
  end
  c = load(matfile);
  if ~isfield(c, 'scaled') || ~isfield(c.scaled, 'modes')
    error('ppmc_check_cert:format', '%s: no struct ''scaled.modes'' (not written by ppmc-verify certify --mat?)', matfile);
  end
  multipliers = strtrim(char(c.multipliers));
  ok = true;
  say(verbose, 'ppmc_check_cert: %s (kind %s, variant %s, multipliers %s)\n', matfile, strtrim(char(c.kind)), ...
      strtrim(char(c.variant)), multipliers);
  modes = c.scaled.modes;
  orig = c.modes;
  for j = 1:numel(modes)
    m = modes{j};
    o = orig{j};
    name = strtrim(char(m.name));
    [M, Mabs] = positivity(m);
    pass = check_pd(M, Mabs);
    ok = ok && pass;
    report(verbose, pass, sprintf('positivity[%s]', name), M, Mabs, positivity(o));
    [M, Mabs] = decrease(m);
    pass = check_pd(M, Mabs);
    ok = ok && pass;
    report(verbose, pass, sprintf('decrease[%s]', name), M, Mabs, decrease(o));
    for X = {'U', 'W'}
      V = m.(X{1});
      if isempty(V)
        continue
      end
      if strcmp(multipliers, 'pd')
        pass = check_pd(V, abs(V));
        ok = ok && pass;
        report(verbose, pass, sprintf('pd[%s%d]', X{1}, j - 1), V, abs(V), o.(X{1}));
      else
        pass = all(V(:) >= 0) && norm(V - V', 1) <= 8 * eps * norm(V, 1);
        ok = ok && pass;
        say(verbose, '%s nonneg[%s%d]: min entry %.3g\n', mark(pass), X{1}, j - 1, min(V(:)));
      end
    end
  end
  if ok
    say(verbose, 'all LMIs hold in the scaled coordinates (floating point with a round-off shift)\n');
  else
    say(verbose, 'some LMI FAILS in the scaled coordinates\n');
  end
  say(verbose, 'the exact check: ppmc-verify check-cert FILE.json\n');
end

function [M, Mabs] = positivity(m)
  P = m.P;
  S = m.S;
  M = P;
  Mabs = abs(P);
  if ~isempty(m.W)
    M = P - m.E' * m.W * m.E;
    Mabs = abs(P) + abs(m.E') * abs(m.W) * abs(m.E);
  end
  M = S' * M * S;
  Mabs = abs(S') * Mabs * abs(S);
  M = (M + M') / 2;
end

function [M, Mabs] = decrease(m)
  A = m.A;
  P = m.P;
  S = m.S;
  M = A' * P + P * A;
  Mabs = abs(A') * abs(P) + abs(P) * abs(A);
  if ~isempty(m.U)
    M = M + m.E' * m.U * m.E;
    Mabs = Mabs + abs(m.E') * abs(m.U) * abs(m.E);
  end
  M = -(S' * M * S);
  Mabs = abs(S') * Mabs * abs(S);
  M = (M + M') / 2;
end

function d = shift_of(M, Mabs)
  n = size(M, 1);
  d = 8 * (n + 3) * eps * norm(Mabs, 1);
end

function pass = check_pd(M, Mabs)
  n = size(M, 1);
  [~, p] = chol(M - shift_of(M, Mabs) * eye(n));
  pass = (p == 0);
end

function report(verbose, pass, label, M, Mabs, Morig)
  lam = min(eig((M + M') / 2));
  lo = min(eig((Morig + Morig') / 2));
  hi = max(abs(eig((Morig + Morig') / 2)));
  say(verbose, '%s %s: scaled min eig %.4g (round-off shift %.2g); original coordinates min eig %.3g of max %.3g\n', ...
      mark(pass), label, lam, shift_of(M, Mabs), lo, hi);
end

function s = mark(pass)
  if pass
    s = 'ok  ';
  else
    s = 'FAIL';
  end
end

function say(verbose, varargin)
  if verbose
    fprintf(varargin{:});
  end
end
