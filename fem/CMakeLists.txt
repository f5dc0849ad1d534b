# fem: see issue 5
