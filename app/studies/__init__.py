"""Studies of the application, beside it: ``soak`` (random strokes through the controller,
``curlsculpt bench --soak``) and ``window_bench`` (the real window's lag and cost,
``curlsculpt bench --window``).  Only the command line imports them."""
