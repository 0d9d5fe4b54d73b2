// lamiflow report plots (templates/report/report.js): Chart.js charts of the history series
// in report_data.js (window.LAMIFLOW_REPORT.series, decimated; history.csv has every sample).
(function () {
  'use strict';
  var data = window.LAMIFLOW_REPORT || { series: {} };
  var s = data.series || {};
  var drawn = 0;
  var COLOURS = ['#1f77b4', '#d62728', '#2ca02c', '#ff7f0e', '#9467bd', '#8c564b', '#17becf'];

  function points(xs, ys, positive) {
    var out = [];
    if (!xs || !ys) return out;
    for (var i = 0; i < Math.min(xs.length, ys.length); ++i) {
      var x = xs[i], y = ys[i];
      if (x === null || y === null || !isFinite(x) || !isFinite(y)) continue;
      if (positive && !(y > 0)) continue;
      out.push({ x: x, y: y });
    }
    return out;
  }

  function hide(id, why) {
    var canvas = document.getElementById(id);
    if (!canvas) return;
    var fig = canvas.closest('figure');
    var p = document.createElement('p');
    p.className = 'note';
    p.textContent = why;
    canvas.parentNode.replaceWith(p);
    if (fig) fig.classList.add('empty');
  }

  function chart(id, datasets, xTitle, yTitle, options) {
    options = options || {};
    datasets = datasets.filter(function (d) { return d.data.length > 0; });
    if (!datasets.length) { hide(id, options.empty || 'Not recorded in this run.'); return; }
    datasets.forEach(function (d, i) {
      d.borderColor = d.borderColor || COLOURS[i % COLOURS.length];
      d.backgroundColor = d.borderColor;
      d.showLine = true;
      d.pointRadius = 0;
      d.borderWidth = 1.6;
      d.fill = false;
    });
    new Chart(document.getElementById(id), {
      type: 'scatter',
      data: { datasets: datasets },
      options: {
        animation: false,
        responsive: true,
        maintainAspectRatio: false,
        parsing: false,
        plugins: { legend: { display: datasets.length > 1, position: 'bottom' }, tooltip: { enabled: true } },
        scales: {
          x: { type: 'linear', reverse: !!options.reverseX, title: { display: true, text: xTitle } },
          y: { type: options.logY ? 'logarithmic' : 'linear', title: { display: true, text: yTitle } }
        }
      }
    });
    ++drawn;
  }

  var t = s.time;
  if (s.gap && s.press_force) {
    var force = [{ label: 'press force', data: points(s.gap, s.press_force) }];
    Object.keys(s).forEach(function (k) {
      if (k.indexOf('tool_force_') === 0) force.push({ label: k.substring(11), data: points(s.gap, s[k]) });
    });
    if (force.length > 1) force[0].borderColor = '#000000';
    chart('plot-force', force, 'gap (mm), closing to the right', 'force (N)', { reverseX: true });
  } else if (s.press_force) {
    chart('plot-force', [{ label: 'press force', data: points(t, s.press_force) }], 'time (s)', 'force (N)');
  } else {
    hide('plot-force', 'No press in this run.');
  }
  chart('plot-energy', [
    { label: 'kinetic', data: points(t, s.kinetic_energy, true) },
    { label: 'internal', data: points(t, s.internal_energy, true) },
    { label: 'external work', data: points(t, s.external_work, true) },
    { label: 'viscous dissipation', data: points(t, s.viscous_dissipation, true) },
    { label: 'hourglass', data: points(t, s.hourglass_energy, true) }
  ], 'time (s)', 'energy (mJ)', { logY: true });
  var keIe = [], keW = [];
  if (t && s.kinetic_energy) {
    for (var i = 0; i < t.length; ++i) {
      var ke = s.kinetic_energy[i];
      if (s.internal_energy && s.internal_energy[i] > 0 && ke > 0) keIe.push({ x: t[i], y: ke / s.internal_energy[i] });
      if (s.external_work && s.external_work[i] > 0 && ke > 0) keW.push({ x: t[i], y: ke / s.external_work[i] });
    }
  }
  chart('plot-quasistatic', [{ label: 'KE / IE', data: keIe }, { label: 'KE / W_ext', data: keW }], 'time (s)', 'ratio', { logY: true });
  chart('plot-dt', [{ label: 'dt', data: points(t, s.dt, true) }], 'time (s)', 'time step (s)', { logY: true });
  chart('plot-mass', [{ label: 'added mass ratio', data: points(t, s.added_mass_ratio) }], 'time (s)', 'added mass / physical mass',
        { empty: 'No mass scaling in this run.' });
  document.body.setAttribute('data-charts', String(drawn));
})();
