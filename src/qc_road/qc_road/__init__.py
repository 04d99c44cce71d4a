"""Road profiles for the quarter-car SIL and the road node that publishes them."""
