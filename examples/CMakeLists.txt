# examples: see issue 5
