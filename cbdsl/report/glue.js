// The report's glue (see cbdsl/report/html.py): the time plots' cursor follows the
// replay's frame, and a click on a time plot shows the frame nearest that time.
// The two plots' ids come from the script tag's data attributes.
(function (replayId, plotsId) {
  window.addEventListener("load", function () {
    var replay = document.getElementById(replayId);
    var plots = document.getElementById(plotsId);
    if (!replay || !plots || !replay.on || !plots.on) { return; }
    var sliders = replay.layout.sliders || [];
    var names = sliders.length ? sliders[0].steps.map(function (s) { return s.value; }) : [];

    function cursor(name) {
      var t = parseFloat(name);
      if (isFinite(t)) { Plotly.relayout(plots, {"shapes[0].x0": t, "shapes[0].x1": t}); }
    }

    function nearest(t) {
      var best = names[0];
      names.forEach(function (n) {
        if (Math.abs(parseFloat(n) - t) < Math.abs(parseFloat(best) - t)) { best = n; }
      });
      return best;
    }

    replay.on("plotly_animatingframe", function (e) { cursor(e.name); });
    replay.on("plotly_sliderchange", function (e) { cursor(e.step.value); });
    plots.on("plotly_click", function (e) {
      if (!e.points.length || !names.length) { return; }
      var frame = {duration: 0, redraw: true};
      Plotly.animate(replay, [nearest(e.points[0].x)],
                     {mode: "immediate", frame: frame, transition: {duration: 0}});
    });
  });
})(document.currentScript.dataset.replay, document.currentScript.dataset.plots);
